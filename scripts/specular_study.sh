#!/usr/bin/env bash
# The specular-occlusion study of docs/verification.md: every model with a specular term against the
# CPU ground truth on the occlusion scenes, specular term alone (--terms specular) and the full
# material, at n = 1, 8, 32, 100; 256x256, 1024 rays per vertex, 256 reference samples per pixel
# (the table reports RMSE with the reference's noise removed). Writes OUT/<scene>-{specular,all}.json
# and error figures; summarise with scripts/specular_table.py OUT.
set -euo pipefail
out=${1:?usage: specular_study.sh OUT_DIR [AMBIENT_BINARY]}
bin=${2:-target/release/ambient}
mkdir -p "$out"
for scene in canopy slot corner openings ring cave stairs torus-knot bowl well sphere; do
  for terms in specular all; do
    "$bin" compare "assets/scenes/$scene.glb" --terms "$terms" --ia 1 --ks 1 --exponents 1,8,32,100 \
      --rays 1024 --size 256x256 -q --json "$out/$scene-$terms.json" \
      --error-figure "$out/$scene-$terms-errors.png" > "$out/$scene-$terms.txt"
  done
done

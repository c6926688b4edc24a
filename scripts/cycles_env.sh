#!/usr/bin/env bash
# `ambient render --model lambert --env MAP --env-rotation DEG --kd 0.3183099 --ks 0 --ka 0 --ia 1`
# (and lambert-ao) against Blender Cycles given the same glTF and the same world, each material a
# Diffuse BSDF of its base colour, no bounces (scripts/cycles_lambert.py): the check of
# docs/verification.md#environment-lighting. The GPU renders 4×4 supersampled.
#   scripts/cycles_env.sh SCENE.glb MAP DEG EYE TARGET OUTDIR [W H SPP FOV]
# Needs `apt install blender` (Debian's 3.4) and a built `target/release/ambient`.
set -euo pipefail
scene=$1 map=$2 deg=$3 eye=$4 target=$5 out=$6
w=${7:-240} h=${8:-160} spp=${9:-1024} fov=${10:-40}
here="$(cd "$(dirname "$0")" && pwd)"
bin="$here/../target/release/ambient"
mkdir -p "$out"
blender -b -P "$here/cycles_lambert.py" -- "$scene" "$out/cycles.exr" "$w" "$h" "$spp" "$eye" "$target" "$fov" "$map" "$deg" \
  > "$out/blender.log" 2>&1
for model in lambert lambert-ao; do
  "$bin" render "$scene" --model "$model" --env "$map" --env-rotation "$deg" --kd 0.3183099 --ks 0 --ka 0 --ia 1 \
    --albedo material --eye "$eye" --target "$target" --fov "$fov" --size "$((4 * w))x$((4 * h))" \
    --out "$out/$model.exr" -q
done
blender -b -P "$here/cycles_env_compare.py" -- "$out/lambert.exr" "$out/lambert-ao.exr" "$out/cycles.exr" 4 2>/dev/null \
  | grep -E "PSNR|ratio"

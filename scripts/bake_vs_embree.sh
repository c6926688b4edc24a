#!/usr/bin/env bash
# The bake against Embree 4 on the same meshes, alternated round by round so that the shared
# machine's slow spells fall on both (docs/performance.md, "The bake"): per round, each binary's
# `ambient bake MESH --no-cache --refine off --stats` (256 rays, or RAYS=K; 2 threads: its Mrays/s), then
# scripts/embree_rays.py on the mesh's cosine rays in the file's vertex order, on the bake's own mix,
# and on the cosine rays in the bake's own vertex order (a Morton curve; two timed passes each, their
# mean). Prints one line per round and the per-round ratios of every binary to Embree's cosine rays
# in either order.
#   [RAYS=K] scripts/bake_vs_embree.sh MESH ROUNDS BINARY [BINARY...]
# Needs `pip install embreex trimesh scipy`; the scans come from scripts/scan_inputs.sh.
set -euo pipefail
mesh=${1:?usage: bake_vs_embree.sh MESH ROUNDS BINARY [BINARY...]}
rounds=${2:?usage: bake_vs_embree.sh MESH ROUNDS BINARY [BINARY...]}
shift 2
[ "$#" -gt 0 ] || { echo "usage: bake_vs_embree.sh MESH ROUNDS BINARY [BINARY...]" >&2; exit 2; }
[ -f "$mesh" ] || { echo "$mesh: no such file" >&2; exit 1; }
here="$(cd "$(dirname "$0")" && pwd)"
rays=${RAYS:-256}
embree() {
  python3 "$here/embree_rays.py" "$mesh" --rays "$rays" --repeat 2 --mix "$1" --order "$2" \
    | awk '/Mrays/ { for (i = 1; i <= NF; i++) if ($i == "Mrays/s,") { s += $(i - 1); k++ } }
           END { if (k == 0) exit 1; printf "%.2f", s / k }'
}
for r in $(seq "$rounds"); do
  line="round $r (Mrays/s):"
  bakes=()
  for b in "$@"; do
    m=$("$b" bake "$mesh" --rays "$rays" --no-cache --refine off --stats 2>/dev/null | awk '/^throughput/ { print $2 }')
    [ -n "$m" ] || { echo "$b: no throughput from ambient bake --stats" >&2; exit 1; }
    bakes+=("$m")
    line="$line $(basename "$b") $m"
  done
  cosine=$(embree cosine file)
  mix=$(embree bake file)
  sorted=$(embree cosine morton)
  line="$line, Embree cosine $cosine, Embree bake's mix $mix, Embree cosine in Morton order $sorted;"
  line="$line ratios to Embree cosine:"
  for m in "${bakes[@]}"; do
    line="$line $(awk -v a="$m" -v b="$cosine" 'BEGIN { printf "%.2f", a / b }')"
  done
  line="$line; in Morton order:"
  for m in "${bakes[@]}"; do
    line="$line $(awk -v a="$m" -v b="$sorted" 'BEGIN { printf "%.2f", a / b }')"
  done
  echo "$line"
done

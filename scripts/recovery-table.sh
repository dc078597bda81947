#!/usr/bin/env bash
# Regenerates the recovery tables of docs/model-and-fit.md: sphere and bunny, 32 lights, 1% noise,
# both methods. Usage: scripts/recovery-table.sh [OUT_DIR]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
glint="${GLINT_BUILD_DIR:-$root/build}/server/glint"
out="${1:-/tmp/glint-recovery}"
for scene in sphere32 bunny32; do
  dir="$out/$scene"
  "$glint" simulate "$root/scenes/$scene.json" --out "$dir" 2>/dev/null
  for method in robust seed; do
    "$glint" fit --mesh "$dir/mesh.ply" --camera "$dir/camera.json" --lights "$dir/lights.lp" \
      --method "$method" --model per-vertex --out "$dir/fit_$method.ply" 2>/dev/null > /dev/null
    echo "### $scene, --method $method"
    echo '```'
    echo "glint compare --truth $dir/truth.ply --fit $dir/fit_$method.ply"
    "$glint" compare --truth "$dir/truth.ply" --fit "$dir/fit_$method.ply"
    echo '```'
  done
done

#!/usr/bin/env bash
# The shared model against the per-vertex fit on simulated captures: a sphere of four
# hand-set materials (one sharp lobe, shininess 500; one matte) and the bunny in four
# MERL-derived materials, each under 24 and 48 spiral lights with 1% sensor noise.
# Prints, per scene and model, `glint compare`'s specular-covered row (every fitted
# vertex with a usable sample within 15 degrees of its mirror direction, whatever the
# fit calls determined) and the held-out relighting PSNR (`glint evaluate`, every 4th
# photo held out, the whole silhouette). Usage: scripts/shared-accuracy.sh [OUT_DIR]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
glint="${GLINT_BUILD_DIR:-$root/build}/server/glint"
out="${1:-/tmp/glint-shared-accuracy}"
echo "| scene | lights | model | specular-covered vertices | ks within 10% | ks rel. bias (mean) | shininess |rel| (median) | held-out PSNR lin / sRGB (dB) |"
echo "|---|---|---|---|---|---|---|---|"
for scene in sphere_sharp32 bunny32; do
  for count in 24 48; do
    dir="$out/${scene%32}$count"
    mkdir -p "$dir"
    sed "s/\"count\": 32/\"count\": $count/" "$root/scenes/$scene.json" > "$dir/scene.json"
    "$glint" simulate "$dir/scene.json" --out "$dir" > /dev/null 2>&1
    "$glint" evaluate --mesh "$dir/mesh.ply" --camera "$dir/camera.json" --lights "$dir/lights.lp" --stride 4 \
      > "$dir/evaluate.md" 2>/dev/null
    for model in per-vertex shared; do
      "$glint" fit --mesh "$dir/mesh.ply" --camera "$dir/camera.json" --lights "$dir/lights.lp" --model "$model" \
        --out "$dir/fit_$model.ply" > /dev/null 2>&1
      row=$("$glint" compare --truth "$dir/truth.ply" --fit "$dir/fit_$model.ply" | grep '^| specular-covered')
      mean=$(grep '^| mean' "$dir/evaluate.md" || true)
      # The mean row: | mean of N | | pixels | then RMSE lin, PSNR lin, RMSE sRGB, PSNR sRGB per model.
      if [ "$model" = per-vertex ]; then psnr=$(echo "$mean" | awk -F'|' '{printf "%.2f / %.2f", $6, $8}');
      else psnr=$(echo "$mean" | awk -F'|' '{printf "%.2f / %.2f", $10, $12}'); fi
      echo "$row" | awk -F'|' -v s="${scene%32}" -v c="$count" -v m="$model" -v p="$psnr" \
        '{for (i = 2; i <= 14; ++i) gsub(/ /, "", $i);
          printf "| %s | %s | %s | %s | %s | %s | %s | %s |\n", s, c, m, $9, $12, $11, $13, p}'
    done
  done
done

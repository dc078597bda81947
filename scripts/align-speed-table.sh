#!/usr/bin/env bash
# docs/alignment.md's speed table: glint bench-align with the CLI's refinement
# settings (3 levels, 150 evaluations per level, finest level <= 480 px) and with
# glintd's interactive ones (2 levels, 80 evaluations, <= 320 px; AlignServiceOptions),
# each on the CPU rasteriser and on GL (llvmpipe where there is no GPU), in one run so
# the rows compare. Usage: scripts/align-speed-table.sh [SEEDS] (default 3)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
glint="${GLINT_BUILD_DIR:-$root/build}/server/glint"
seeds="${1:-3}"
for renderer in cpu gl; do
  for preset in cli daemon; do
    if [ "$preset" = cli ]; then flags=(--levels 3 --evaluations 150 --max-width 480)
    else flags=(--levels 2 --evaluations 80 --max-width 320); fi
    echo "### $preset settings, renderer $renderer"
    echo '```'
    echo "glint bench-align --seeds $seeds --methods none,mc --renderer $renderer ${flags[*]}"
    "$glint" bench-align --seeds "$seeds" --methods none,mc --renderer "$renderer" "${flags[@]}" 2>/dev/null
    echo '```'
  done
done

#!/usr/bin/env bash
# Regenerates the benchmark figures of docs/performance.md's "Current figures" section in one
# run: builds, runs every benchmark of the fit (throughput, latency, Ceres, accuracy
# against time with its plot, memory, per-photo sampling), writes each table to
# docs/bench/NAME.md (the command that made it on its first line) and replaces the
# block of docs/performance.md between <!-- bench:NAME --> and <!-- /bench:NAME --> with it.
# Benchmarks time real work; run this on an otherwise idle machine (about 15 minutes
# on a 2-core machine without a GPU). Usage: scripts/bench.sh [NAME ...] (default all).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh"
glint="${GLINT_BUILD_DIR:-$root/build}/server/glint"
out="$root/docs/bench"
mkdir -p "$out"
cd "$root"

# name | command (run from the repository root; "glint" is the built binary)
benches=(
  "throughput|glint bench --vertices 250000 --photos 64 --backends cpu,cpu-simd,gl --cycles 4 --simd-isas sse2,avx2,avx512 --simd-cycles two-pass,fused"
  "throughput-sizes|glint bench --vertices 10000,100000,1000000 --photos 16,64,256 --backends cpu-simd,gl --cycles 2"
  "latency|glint bench-latency --backend cpu-simd --photos 64 --planner both --steps 1 --model shared"
  "latency-per-vertex|glint bench-latency --backend cpu-simd --photos 64 --planner both --steps 1 --model per-vertex"
  "latency-verified|glint bench-latency --backend cpu-simd --photos 64 --planner uncertainty --steps 1 --incremental verified"
  "latency-past-bounds-verify|glint bench-latency --backend cpu-simd --photos 64 --planner uncertainty --steps 1 --past-bounds verify"
  "latency-back-to-back|glint bench-latency --backend cpu-simd --photos 64 --planner uncertainty --steps 1 --background none"
  "ceres|glint bench-ceres"
  "accuracy|glint bench-accuracy --out docs"
  "memory|glint bench-memory --vertices 1000000 --photos 256 --ram-budget-mb 1024 --no-refine"
  "sample|glint bench-sample --vertices 250000,1000000 --images 640,2048 --photos 3"
)

wanted=("$@")
for entry in "${benches[@]}"; do
  name="${entry%%|*}"
  cmd="${entry#*|}"
  if ((${#wanted[@]})) && [[ ! " ${wanted[*]} " == *" $name "* ]]; then continue; fi
  echo "== $name: $cmd" >&2
  file="$out/$name.md"
  {
    echo "\$ $cmd"
    echo "# $(date -u +%Y-%m-%dT%H:%MZ), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), load before: $(cut -d' ' -f1 /proc/loadavg)"
    echo
    # shellcheck disable=SC2086
    "$glint" ${cmd#glint }
  } > "$file.tmp" 2> "$out/$name.log"
  rm -f "$out/$name.log"
  mv "$file.tmp" "$file"
  # The docs/performance.md block: a fenced copy of the file.
  awk -v name="$name" -v file="$file" '
    $0 == "<!-- bench:" name " -->" { print; print "```"; while ((getline line < file) > 0) print line; print "```"; skip = 1; next }
    $0 == "<!-- /bench:" name " -->" { skip = 0 }
    !skip { print }
  ' docs/performance.md > docs/performance.md.tmp
  mv docs/performance.md.tmp docs/performance.md
done
echo "tables in $out; docs/performance.md blocks updated" >&2

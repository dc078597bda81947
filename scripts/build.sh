#!/usr/bin/env bash
# Configures and builds Glint into build/ (incremental; safe to run twice).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${GLINT_BUILD_DIR:-$root/build}"
launcher=()
# ccache, when installed, makes rebuilds in other checkouts of the tree cheap.
if command -v ccache > /dev/null; then
  export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$(dirname "$root")}"
  export CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-1}"  # -g builds: do not key the cache on the build folder
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo "${launcher[@]}" > /dev/null
cmake --build "$build" -j"$(nproc)"

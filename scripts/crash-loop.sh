#!/usr/bin/env bash
# Kills glintd at random moments during concurrent uploads, simulated-camera captures,
# photo removals and session deletes, restarts it, and checks that every acknowledged
# photo, record, removal and delete survived byte for byte (scripts/crash_loop.py).
#   scripts/crash-loop.sh [N]    (N cycles, default 100; GLINT_BUILD_DIR: where glintd is, default build/)
# Exits 1 when anything acknowledged was lost or a request was answered 5xx.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${GLINT_BUILD_DIR:-$root/build}"
glintd="$build/server/glintd"
[ -f "$glintd" ] && [ -x "$glintd" ] || { echo "crash-loop: no glintd in $build (scripts/build.sh)" >&2; exit 2; }
exec python3 "$root/scripts/crash_loop.py" --glintd "$glintd" --cycles "${1:-100}" ${GLINT_CRASH_LOOP_SEED:+--seed "$GLINT_CRASH_LOOP_SEED"}

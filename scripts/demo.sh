#!/usr/bin/env bash
# The README's run command: installs what is missing, builds, then runs the demo
# (simulate the built-in scene, fit it with both methods, print the recovery tables).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
build="${GLINT_BUILD_DIR:-$root/build}"
exec "$build/server/glint" demo "$@"

#!/usr/bin/env bash
# The README's run command: installs what is missing, builds, then starts glintd on
# 127.0.0.1 with the simulated camera rendering the built-in demo scene. Safe to run
# twice: the data folder and its token are kept, the build is incremental.
#   GLINTD_PORT (8321), GLINTD_DATA_DIR (~/glintd-demo-data) override the defaults;
#   `scripts/demo.sh --offline` runs the old offline demo (simulate, fit, tables) instead.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
build="${GLINT_BUILD_DIR:-$root/build}"
if [ "${1:-}" = "--offline" ]; then
  shift
  exec "$build/server/glint" demo "$@"
fi
port="${GLINTD_PORT:-8321}"
data="${GLINTD_DATA_DIR:-$HOME/glintd-demo-data}"
mkdir -p "$data"
# One admin token for the demo, made once and kept beside the data (mode 600).
token_file="$data/demo-token"
if [ ! -s "$token_file" ]; then
  (umask 077; od -An -N16 -tx1 /dev/urandom | tr -d ' \n' > "$token_file")
fi
token="$(cat "$token_file")"
web=()
[ -f "$root/web/index.html" ] && web=(--web-dir "$root/web")
cat <<MSG
glintd demo: http://127.0.0.1:$port  (data in $data)
  token (admin): $token   (also in $token_file)
  try:  curl -s -X POST http://127.0.0.1:$port/api/v1/sessions -H "Authorization: Bearer $token" \\
          -H 'Content-Type: application/json' -d '{"source": "demo", "id": "demo"}'
        curl -s -X POST "http://127.0.0.1:$port/api/v1/sessions/demo/capture?wait=fit" \\
          -H "Authorization: Bearer $token" -d '{"light_dir_rti": [0.3, 0.4, 0.87]}'
        curl -s http://127.0.0.1:$port/api/v1/sessions/demo/suggestions
  stop with Ctrl-C (every acknowledged photo is on disk; a restart replays them)
MSG
# The token goes through the environment, not the command line (which `ps` shows).
GLINTD_TOKENS="admin:$token:demo" exec "$build/server/glintd" --bind 127.0.0.1 --port "$port" \
  --data-dir "$data" --camera sim "${web[@]}" "$@"

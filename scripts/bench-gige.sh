#!/usr/bin/env bash
# Photo-to-suggestion through glintd against Aravis' standalone fake GigE Vision camera
# (arv-fake-gv-camera-0.8 -i 127.0.0.1, its own process speaking GVCP/GVSP over UDP):
# the camera opened by its device id with its defaults at full sensor size (2048 x 2048
# Mono16), a demo session whose mesh is the bumpy sphere at SUBDIV subdivisions seen by
# a 2048 x 2048 camera, PHOTOS captures with ?wait=fit per stored-file format. Each
# capture is timed by curl from the request to the 201 that carries the fitted session
# (frame transfer, store in parallel with the fit, fit, plan: photo to suggestion);
# The other columns are medians in ms of the capture's timing_ms (camera: the frame from
# the camera thread; prepare: the fit's photo and light; store: encode and durable write,
# while the fit runs; fit wait: after the store until the fit published) and the fit's
# own time for the photo (last_photo_ms). The fake's frames are its
# own pattern, not a render: the times are the path's, the fit is not judged.
# Usage: scripts/bench-gige.sh [PHOTOS] [SUBDIV] [FORMATS] [MODE]
#   (defaults 16, 5, "tiff png", triggered)
set -euo pipefail
[ -n "${BENCH_DEBUG:-}" ] && set -x
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${GLINT_BUILD_DIR:-$root/build}"
photos="${1:-16}"
subdiv="${2:-5}"
formats="${3:-tiff png}"
mode="${4:-triggered}"
token=bench-operator-token-0123456789
work="$(mktemp -d)"
fake_pid=""
daemon_pid=""
cleanup() {
  [ -n "$daemon_pid" ] && kill "$daemon_pid" 2> /dev/null && wait "$daemon_pid" 2> /dev/null || true
  [ -n "$fake_pid" ] && kill "$fake_pid" 2> /dev/null && wait "$fake_pid" 2> /dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT

peer() { arv-tool-0.8 -a 127.0.0.1 2> /dev/null | grep -q '(127.0.0.1)'; }
if peer; then
  echo "bench-gige: a GigE Vision peer already answers on 127.0.0.1:3956" >&2
  exit 1
fi
serial="BENCH$$"
arv-fake-gv-camera-0.8 -i 127.0.0.1 -s "$serial" > "$work/fake.log" 2>&1 &
fake_pid=$!
for _ in $(seq 50); do peer && break; sleep 0.1; done

cat > "$work/scene.json" << EOF
{"version": 1, "seed": 3,
 "mesh": {"builtin": "bumpy_sphere", "subdivisions": $subdiv, "radius": 1.0},
 "material": {"type": "patches", "axis": "y", "bands": 2, "materials": [
   {"kd": 0.7, "color": [1.0, 0.55, 0.35], "ks": 0.4, "shininess": 40},
   {"kd": 0.5, "color": [0.4, 0.7, 1.0], "ks": 0.3, "shininess": 20}]},
 "camera": {"width": 2048, "height": 2048, "hfov_deg": 30},
 "lights": {"pattern": "spiral", "count": 12, "min_elevation_deg": 15}}
EOF

echo "scripts/bench-gige.sh $photos $subdiv \"$formats\" $mode"
echo
echo "| stored as | photos | vertices | photo-to-suggestion median ms | p95 ms | max ms | camera | prepare | store | fit wait | fit | packet size | 503 retries |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
for format in $formats; do
  data="$work/data-$format"
  "$build/server/glintd" --port 0 --data-dir "$data" --demo-scene "$work/scene.json" --min-free-mb 0 \
    --camera aravis --camera-id "Aravis-Fake-$serial" --acquisition "$mode" --store-format "$format" \
    --tokens "operator:$token" > "$work/glintd.out" 2> "$work/glintd.err" &
  daemon_pid=$!
  port=""
  for _ in $(seq 300); do
    port="$(sed -n 's|.*listening on http://127.0.0.1:\([0-9]*\).*|\1|p' "$work/glintd.out")"
    [ -n "$port" ] && break
    kill -0 "$daemon_pid" 2> /dev/null || { echo "glintd exited: $(cat "$work/glintd.err")" >&2; exit 1; }
    sleep 0.1
  done
  [ -n "$port" ] || { echo "glintd did not start: $(cat "$work/glintd.err")" >&2; exit 1; }
  api="http://127.0.0.1:$port/api/v1"
  curl -sf -X POST -H "Authorization: Bearer $token" -d '{"source": "demo", "id": "bench"}' "$api/sessions" > /dev/null
  : > "$work/times"
  retries=0
  for i in $(seq 0 $((photos - 1))); do
    light="$(python3 -c "import math; a = 2.39996 * $i; e = math.radians(20 + 60 * $i / max(1, $photos - 1)); \
print('[%f, %f, %f]' % (math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)))")"
    for attempt in 1 2 3; do
      code="$(curl -s -o "$work/resp.json" -w '%{http_code} %{time_total}' -X POST -H "Authorization: Bearer $token" \
        -d "{\"light_dir_rti\": $light}" "$api/sessions/bench/capture?wait=fit")"
      [ "${code%% *}" = 201 ] && break
      retries=$((retries + 1))  # a frame whose packets were dropped: a rig retries
    done
    [ "${code%% *}" = 201 ] || { echo "capture $i failed: $(cat "$work/resp.json")" >&2; exit 1; }
    echo "${code#* } $(jq -r '[.session.fit.last_photo_ms, .session.mesh.vertices, .timing_ms.camera,
      .timing_ms.prepare, .timing_ms.store, .timing_ms.fit_wait] | map(tostring) | join(" ")' "$work/resp.json")" >> "$work/times"
  done
  packet="$(curl -s "$api/camera" | jq '.packet_size')"
  python3 - "$work/times" "$format" "$photos" "$packet" "$retries" << 'EOF'
import sys
rows = [[float(x) for x in l.split()] for l in open(sys.argv[1])]
def col(i): return sorted(r[i] for r in rows)
def median(v): return v[len(v) // 2]
total = [t * 1000 for t in col(0)]
p95 = total[min(len(total) - 1, int(round(0.95 * (len(total) - 1))))]
print("| %s | %s | %d | %.0f | %.0f | %.0f | %.0f | %.0f | %.0f | %.0f | %.0f | %s | %s |" % (
    sys.argv[2], sys.argv[3], rows[0][2], median(total), p95, total[-1], median(col(3)), median(col(4)),
    median(col(5)), median(col(6)), median(col(1)), sys.argv[4], sys.argv[5]))
EOF
  kill "$daemon_pid"
  wait "$daemon_pid" 2> /dev/null || true
  daemon_pid=""
done

#!/usr/bin/env bash
# deploy/ against the real thing: Debian's Prometheus scrapes two glintd on 127.0.0.1 through
# the shipped configuration (deploy/prometheus), loads the shipped alert rules, and the photo
# counters of a session captured on one rig rise through Prometheus' HTTP API; every query of
# the Grafana dashboard (deploy/grafana) is valid PromQL, returns data, and names only metrics
# glintd exports. Usage: monitoring_test.sh GLINTD SOURCE_DIR. Exit 77 (skip) without
# prometheus, curl or node.
set -euo pipefail
glintd="$1"
src="$2"
for tool in prometheus promtool curl node; do
  if ! command -v "$tool" > /dev/null; then
    echo "SKIPPED: monitoring: $tool is not installed (scripts/install-deps.sh installs it)"
    exit 77
  fi
done
work="$(mktemp -d /tmp/glint-monitoring.XXXXXX)"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done
  wait 2> /dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; for f in "$work"/*.log; do echo "== $f" >&2; tail -20 "$f" >&2; done; exit 1; }
json() { node -e "let s='';process.stdin.on('data',d=>s+=d).on('end',()=>{const j=JSON.parse(s);console.log(($1)(j))})"; }
free_port() { node -e 'const s=require("net").createServer();s.listen(0,"127.0.0.1",()=>{console.log(s.address().port);s.close()})'; }

# The shipped files, checked as they are.
promtool check rules "$src/deploy/prometheus/glintd-alerts.yml"
(cd "$src/deploy/prometheus" && promtool test rules glintd-alerts.test.yml)

# Two rigs: glintd with the simulated camera on a small scene, ephemeral ports.
cat > "$work/scene.json" << 'SCENE'
{"version": 1, "seed": 3,
 "mesh": {"builtin": "sphere", "subdivisions": 3, "radius": 1.0},
 "material": {"type": "uniform", "params": {"kd": 0.6, "color": [1, 0.8, 0.6], "ks": 0.3, "shininess": 30}},
 "camera": {"width": 64, "height": 64, "hfov_deg": 30},
 "lights": {"pattern": "spiral", "count": 8, "min_elevation_deg": 20},
 "effects": {"specular": {}, "quantization": {"bits": 16}}}
SCENE
token=monitoring-operator-token
start_rig() {  # name -> sets port_<name>
  local name="$1"
  "$glintd" --port 0 --data-dir "$work/data-$name" --demo-scene "$work/scene.json" --planner seed-bins \
    --min-free-mb 0 --tokens "operator:$token" > "$work/glintd-$name.log" 2>&1 &
  pids+=($!)
  local port=""
  for _ in $(seq 200); do
    port=$(sed -n 's/.*listening on http:\/\/127\.0\.0\.1:\([0-9]*\).*/\1/p' "$work/glintd-$name.log" | head -1)
    [ -n "$port" ] && break
    sleep 0.1
  done
  [ -n "$port" ] || fail "glintd $name did not start"
  eval "port_$name=$port"
}
start_rig a
start_rig b

# Prometheus with the shipped configuration; the rig list and a short interval for the test.
mkdir -p "$work/prom/rigs"
cp "$src/deploy/prometheus/prometheus.yml" "$src/deploy/prometheus/glintd-alerts.yml" "$work/prom/"
sed -i 's/scrape_interval: 15s/scrape_interval: 1s/; s/evaluation_interval: 15s/evaluation_interval: 1s/' "$work/prom/prometheus.yml"
cat > "$work/prom/rigs/test.yml" << RIGS
- targets: ['127.0.0.1:$port_a']
  labels: {rig: a}
- targets: ['127.0.0.1:$port_b']
  labels: {rig: b}
RIGS
promtool check config "$work/prom/prometheus.yml"
prom_port=$(free_port)
prometheus --config.file="$work/prom/prometheus.yml" --storage.tsdb.path="$work/prom/data" \
  --web.listen-address="127.0.0.1:$prom_port" > "$work/prometheus.log" 2>&1 &
pids+=($!)
prom="http://127.0.0.1:$prom_port"
query() { curl -fsS --get "$prom/api/v1/query" --data-urlencode "query=$1"; }

# Both targets up.
up=0
for _ in $(seq 120); do
  up=$(curl -fsS "$prom/api/v1/targets" 2> /dev/null |
       json 'j=>j.data.activeTargets.filter(t=>t.labels.job==="glintd"&&t.health==="up").length' || echo 0)
  [ "$up" = 2 ] && break
  sleep 0.5
done
[ "$up" = 2 ] || fail "Prometheus sees $up of 2 glintd targets up"
echo "both rigs up in Prometheus"

# The alert rules are loaded and evaluate without errors.
rules=$(curl -fsS "$prom/api/v1/rules" |
        json 'j=>{const g=j.data.groups.find(g=>g.name==="glintd");return g?g.rules.filter(r=>r.health==="ok").length+"/"+g.rules.length:"none"}')
[ "$rules" = 9/9 ] || fail "glintd alert rules healthy: $rules (want 9/9)"
echo "alert rules: $rules healthy"

# A session on rig a: three captures; rig a's counter rises to 3 in Prometheus, rig b's stays 0.
a="http://127.0.0.1:$port_a"
curl -fsS -X POST "$a/api/v1/sessions" -H "Authorization: Bearer $token" -H 'Content-Type: application/json' \
  -d '{"source": "demo", "id": "watched"}' > /dev/null
for light in "[0.3, 0.4, 0.87]" "[-0.5, 0.2, 0.84]" "[0.1, -0.6, 0.79]"; do
  curl -fsS -X POST "$a/api/v1/sessions/watched/capture?wait=fit" -H "Authorization: Bearer $token" \
    -H 'Content-Type: application/json' -d "{\"light_dir_rti\": $light}" > /dev/null
done
stored=""
for _ in $(seq 60); do
  stored=$(query 'glintd_photos_stored_total{rig="a"}' | json 'j=>j.data.result.length?j.data.result[0].value[1]:"none"')
  [ "$stored" = 3 ] && break
  sleep 0.5
done
[ "$stored" = 3 ] || fail "glintd_photos_stored_total{rig=\"a\"} = $stored in Prometheus (want 3)"
other=$(query 'glintd_photos_stored_total{rig="b"}' | json 'j=>j.data.result[0].value[1]')
[ "$other" = 0 ] || fail "rig b stored $other photos (want 0)"
sessions=$(query 'glintd_sessions{rig="a"}' | json 'j=>j.data.result[0].value[1]')
[ "$sessions" = 1 ] || fail "glintd_sessions{rig=\"a\"} = $sessions (want 1)"
echo "photos stored through Prometheus: rig a $stored, rig b $other"

# The dashboard: every query valid and answered; only metrics glintd exports.
curl -fsS "$a/metrics" | sed -n 's/^\(glintd_[a-z_]*\).*/\1/p' | sort -u > "$work/exported.txt"
node - "$src/deploy/grafana/glintd-dashboard.json" "$work/exported.txt" "$prom" << 'NODE'
const fs = require('fs');
const [dashFile, exportedFile, prom] = process.argv.slice(2);
const dash = JSON.parse(fs.readFileSync(dashFile, 'utf8'));
const exported = new Set(fs.readFileSync(exportedFile, 'utf8').split('\n').filter(Boolean));
const exprs = [];
for (const p of dash.panels) for (const t of p.targets || []) exprs.push([p.title, t.expr]);
for (const a of dash.annotations.list) if (a.expr) exprs.push(['annotation ' + a.name, a.expr]);
if (exprs.length < 10) { console.error(`FAIL: only ${exprs.length} dashboard queries`); process.exit(1); }
(async () => {
  let bad = 0, answered = 0;
  for (const [title, expr] of exprs) {
    for (const m of expr.match(/glintd_[a-z_]+/g) || []) {
      const base = m.replace(/_(bucket|sum|count)$/, '');
      if (!exported.has(m) && !exported.has(base)) { console.error(`FAIL: ${title}: ${m} is not exported`); bad++; }
    }
    const q = expr.replaceAll('$__rate_interval', '1m').replaceAll('$rig', '.*');
    const r = await fetch(`${prom}/api/v1/query?query=${encodeURIComponent(q)}`);
    const j = await r.json();
    if (j.status !== 'success') { console.error(`FAIL: ${title}: ${q}: ${j.error}`); bad++; continue; }
    if (j.data.result.length) answered++;
  }
  // Every panel but the alert annotation (no alert fires here) has series from the two rigs.
  console.log(`dashboard: ${exprs.length} queries valid, ${answered} with data`);
  if (answered < exprs.length - 1) { console.error('FAIL: dashboard queries without data'); bad++; }
  process.exit(bad ? 1 : 0);
})();
NODE
echo "monitoring: OK"

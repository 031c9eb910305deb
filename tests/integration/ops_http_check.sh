#!/bin/sh
# Operator endpoint check: terraloc-server + a 4-vehicle simulated fleet on
# loopback; /healthz, /readyz, /metrics (names, values, promtool when
# installed), /api/sessions, /api/sessions/{id}, /api/map, /api/server, and /.
# Usage: ops_http_check.sh SERVER_BIN TERRALOC_BIN DDS DOMAIN PORT OUTDIR
set -u
SERVER=$1 CLI=$2 DDS=$3 DOMAIN=$4 PORT=$5 OUT=$6
mkdir -p "$OUT"
URL=http://127.0.0.1:$PORT
. "$(dirname "$0")/ops_lib.sh"
start_server
curl -sf "$URL/healthz" | grep -q ok || fail "healthz"
curl -sf "$URL/readyz" | grep -q ready || fail "readyz"
"$CLI" sim --vehicles 4 --duration 12 --dds "$DDS" --domain "$DOMAIN" --json >"$OUT/sim.json" 2>"$OUT/sim.err" &
SIM=$!
# Wait until all four sessions are visible and have samples.
for i in $(seq 1 100); do
  n=$(curl -sf "$URL/api/sessions" | jq '[.sessions[] | select(.samples.total > 100)] | length')
  [ "${n:-0}" -ge 4 ] && break; sleep 0.1
done
[ "${n:-0}" -eq 4 ] || fail "expected 4 sessions with samples, got ${n:-none}"
curl -sf "$URL/api/sessions" >"$OUT/sessions.json" || fail "sessions"
curl -sf "$URL/metrics" >"$OUT/metrics.txt" || fail "metrics"
for name in 'terraloc_samples_total{verdict="accepted"}' 'terraloc_samples_rejected_total{reason="bad_speed"}' \
            terraloc_estimates_published_total terraloc_dds_write_failures_total \
            'terraloc_sessions_active{status="tracking"}' 'terraloc_sample_processing_seconds_bucket{le="+Inf"}' \
            terraloc_sample_processing_seconds_count process_cpu_seconds_total process_resident_memory_bytes; do
  grep -qF "$name " "$OUT/metrics.txt" || fail "metric $name missing"
done
acc=$(grep -F 'terraloc_samples_total{verdict="accepted"}' "$OUT/metrics.txt" | awk '{print $2}')
[ "$acc" -gt 400 ] || fail "accepted samples $acc"
active=$(awk '/^terraloc_sessions_active\{/ {s+=$2} END {print s}' "$OUT/metrics.txt")
[ "$active" -eq 4 ] || fail "active sessions $active"
if command -v promtool >/dev/null; then
  promtool check metrics <"$OUT/metrics.txt" || fail "promtool check metrics"
  echo "promtool check metrics: ok"
else
  fail "promtool not installed (scripts/setup installs the prometheus package)"
fi
if ! command -v prometheus >/dev/null; then
  fail "prometheus not installed (scripts/setup installs it)"
else
  # A real scrape: Prometheus on PORT+1000 must see the target up with our samples.
  printf "global: {scrape_interval: 1s}\nscrape_configs: [{job_name: terraloc, static_configs: [{targets: ['127.0.0.1:%s']}]}]\n" \
    "$PORT" >"$OUT/prometheus.yml"
  rm -rf "$OUT/tsdb"
  prometheus --config.file="$OUT/prometheus.yml" --storage.tsdb.path="$OUT/tsdb" \
    --web.listen-address=127.0.0.1:$((PORT + 1000)) >"$OUT/prometheus.log" 2>&1 &
  PP=$!
  scraped=0
  for i in $(seq 1 80); do
    r=$(curl -sf "http://127.0.0.1:$((PORT + 1000))/api/v1/query?query=sum(terraloc_sessions_active)" \
        | jq -r '.data.result[0].value[1] // 0' 2>/dev/null)
    [ "${r:-0}" -gt 0 ] 2>/dev/null && { scraped=1; break; }; sleep 0.1
  done
  kill $PP; wait $PP 2>/dev/null
  [ $scraped -eq 1 ] || fail "Prometheus returned no series for terraloc_sessions_active"
  echo "prometheus scrape: ok (terraloc_sessions_active = $r)"
fi
id=$(jq -r '.sessions[0].vehicle_id' "$OUT/sessions.json")
curl -sf "$URL/api/sessions/$id" >"$OUT/session.json" || fail "session $id"
jq -e '.vehicle_id and .sensor_profile and .status and (.samples.accepted > 0) and (.pitch_trace | length > 5)
       and (.estimate_latency_s > 0) and .server_id' "$OUT/session.json" >/dev/null || fail "session fields"
code=$(curl -s -o /dev/null -w '%{http_code}' "$URL/api/sessions/no-such-vehicle")
[ "$code" = 404 ] || fail "unknown vehicle gave $code"
curl -sf "$URL/api/map" | jq -e '.segments | length > 0' >/dev/null || fail "map"
curl -sf "$URL/api/server" | jq -e ".dds_vendor == \"$DDS\" and .sessions == 4" >/dev/null || fail "server info"
curl -sf "$URL/" | grep -q '<svg' || fail "dashboard page"
wait $SIM || fail "sim exited non-zero"
kill -INT $SP; wait $SP || fail "server exit status"
echo "ok: $DDS"

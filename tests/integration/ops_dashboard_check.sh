#!/bin/sh
# Dashboard check in headless Chromium: terraloc-server + a 4-vehicle fleet;
# the DOM after the page has polled must hold one vehicle marker per session,
# the road network and the session table; a screenshot is kept in OUTDIR.
# Usage: ops_dashboard_check.sh SERVER_BIN TERRALOC_BIN DDS DOMAIN PORT OUTDIR
set -u
SERVER=$1 CLI=$2 DDS=$3 DOMAIN=$4 PORT=$5 OUT=$6
mkdir -p "$OUT"
URL=http://127.0.0.1:$PORT
. "$(dirname "$0")/ops_lib.sh"
CHROME=$(command -v chromium || command -v chromium-browser || true)
[ -n "$CHROME" ] || { echo "chromium not installed: skipped"; exit 77; }
start_server
"$CLI" sim --vehicles 4 --duration 30 --dds "$DDS" --domain "$DOMAIN" --json >"$OUT/sim.json" 2>"$OUT/sim.err" &
SIM=$!
for i in $(seq 1 100); do
  n=$(curl -sf "$URL/api/sessions" | jq '[.sessions[] | select(.x_m != null)] | length'); [ "${n:-0}" -ge 4 ] && break; sleep 0.1
done
[ "${n:-0}" -eq 4 ] || fail "4 placed sessions expected, got ${n:-none}"
sleep 3  # some pitch history for the strip
FLAGS="--headless --no-sandbox --disable-gpu --disable-background-networking --no-first-run --user-data-dir=$OUT/chrome-profile --virtual-time-budget=4000 --window-size=1300,720"
timeout 60 "$CHROME" $FLAGS --dump-dom "$URL/" >"$OUT/dom.html" 2>"$OUT/chrome.err" || fail "chromium --dump-dom"
ids=$(curl -sf "$URL/api/sessions" | jq -r '.sessions[].vehicle_id')
for id in $ids; do
  grep -q "data-vehicle=\"$id\"" "$OUT/dom.html" || fail "vehicle $id not drawn"
  grep -q "<td>$id</td>" "$OUT/dom.html" || fail "vehicle $id not in the table"
done
roads=$(grep -o 'class="road"' "$OUT/dom.html" | wc -l)
[ "$roads" -gt 0 ] || fail "no roads drawn"
grep -q 'id="pm" fill="none" stroke="#06c" points="[0-9]' "$OUT/dom.html" || fail "pitch strip empty"
timeout 60 "$CHROME" $FLAGS --screenshot="$OUT/dashboard.png" "$URL/" >/dev/null 2>>"$OUT/chrome.err" || fail "screenshot"
[ -s "$OUT/dashboard.png" ] || fail "empty screenshot"
echo "vehicles drawn: $(echo $ids | wc -w), roads: $roads, screenshot: $OUT/dashboard.png"
kill $SIM 2>/dev/null; wait $SIM 2>/dev/null
kill -INT $SP; wait $SP || fail "server exit status"
echo "ok"

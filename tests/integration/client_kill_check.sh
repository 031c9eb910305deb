#!/bin/sh
# One client process killed -9 must not disturb the other vehicles: a fleet of
# 20 vehicles (one client process) and 5 victim vehicles (another) stream for
# 40 s; the victim process is killed 10 s in. Its estimate reader stays
# matched at the server until its participant lease expires; with the Fast
# DDS default lease (20 s) the server's estimate writer then stalled every
# vehicle's answers for 0.9-1.6 s (docs/RELIABILITY.md). The fleet must get
# every answer with no wait between two estimates above MAX_GAP_S.
# Usage: client_kill_check.sh SERVER_BIN CLI_BIN DDS DOMAIN HTTP_PORT OUTDIR [MAX_GAP_S]
set -u
SERVER=$1 CLI=$2 DDS=$3 DOMAIN=$4 PORT=$5 OUT=$6 MAX_GAP=${7:-0.5}
mkdir -p "$OUT"
S= A= V=
fail() {
  echo "FAIL: $*"
  for p in $S $A $V; do kill -9 "$p" 2>/dev/null; done
  exit 1
}
"$SERVER" --dds "$DDS" --domain "$DOMAIN" --http-port "$PORT" >"$OUT/server.log" 2>&1 &
S=$!
for i in $(seq 1 50); do curl -sf "http://127.0.0.1:$PORT/readyz" >/dev/null && break; sleep 0.1; done
curl -sf "http://127.0.0.1:$PORT/readyz" >/dev/null || fail "server not ready"
"$CLI" sim --vehicles 20 --duration 40 --dds "$DDS" --domain "$DOMAIN" --json >"$OUT/fleet.json" 2>"$OUT/fleet.err" &
A=$!
"$CLI" sim --vehicles 5 --duration 40 --dds "$DDS" --domain "$DOMAIN" --id-prefix victim- --json \
  >"$OUT/victim.json" 2>"$OUT/victim.err" &
V=$!
sleep 10
kill -9 "$V" || fail "victim client already gone: $(tail -2 "$OUT/victim.err")"
wait "$V" 2>/dev/null
V=
echo "killed the victim client at $(date +%T.%N)"
wait "$A" || fail "fleet exit status: $(tail -3 "$OUT/fleet.err")"
A=
kill -INT "$S"
wait "$S" || fail "server exit status"
S=
J="$OUT/fleet.json"
jq -e '.vehicles | length == 20' "$J" >/dev/null || fail "fleet size"
jq -e '[.vehicles[].missing] | add == 0' "$J" >/dev/null || fail "missing answers: $(jq -c '[.vehicles[] | {id, missing}]' "$J")"
jq -e --argjson g "$MAX_GAP" '[.vehicles[].max_gap_s] | max < $g' "$J" >/dev/null ||
  fail "an estimate gap above $MAX_GAP s: $(jq -c '[.vehicles[].max_gap_s] | max' "$J") s"
echo "ok: $DDS, 20 vehicles answered in full, largest gap $(jq '[.vehicles[].max_gap_s] | max' "$J") s"

#!/bin/sh
# Session cap (sessions.max_sessions): a fleet larger than the cap gets the
# cap's worth of sessions; every other vehicle is refused (reason
# session_limit, counted in /metrics, logged), the admitted ones are tracked,
# and the server stays up and ready. Usage:
#   session_cap_check.sh SERVER_BIN TERRALOC_BIN DDS DOMAIN PORT OUTDIR
set -u
SERVER=$1 CLI=$2 DDS=$3 DOMAIN=$4 PORT=$5 OUT=$6
mkdir -p "$OUT"
URL=http://127.0.0.1:$PORT
printf '{"sessions": {"max_sessions": 6}}\n' >"$OUT/cap.json"
. "$(dirname "$0")/ops_lib.sh"
start_server --config "$OUT/cap.json"
grep -q "at most 6 sessions" "$OUT/server.log" || fail "start line lacks the cap: $(cat "$OUT/server.log")"
# Fleet A fills the cap; fleet B arrives while A drives and is refused.
timeout 120 "$CLI" sim --vehicles 6 --duration 10 --dds "$DDS" --domain "$DOMAIN" --id-prefix a- --json \
  >"$OUT/sim_a.json" 2>"$OUT/sim_a.err" &
SIM=$!
for i in $(seq 1 100); do
  n=$(curl -sf "$URL/api/sessions" | jq '[.sessions[] | select(.samples.total > 50)] | length')
  [ "${n:-0}" -ge 6 ] && break; sleep 0.1
done
[ "${n:-0}" -eq 6 ] || fail "fleet A: ${n:-no} sessions with samples"
timeout 60 "$CLI" sim --vehicles 4 --duration 3 --dds "$DDS" --domain "$DOMAIN" --id-prefix b- --json \
  >"$OUT/sim_b.json" 2>"$OUT/sim_b.err" && fail "fleet B over the cap was not refused"
grep -q "session_limit" "$OUT/sim_b.err" || fail "fleet B's error lacks the reason: $(cat "$OUT/sim_b.err")"
curl -sf "$URL/healthz" | grep -q ok || fail "healthz after the refusal"
curl -sf "$URL/metrics" >"$OUT/metrics.txt" || fail "metrics"
refused=$(grep -F 'terraloc_opens_refused_total{reason="session_limit"}' "$OUT/metrics.txt" | awk '{print $2}')
[ "${refused:-0}" -ge 1 ] || fail "session_limit refusals ${refused:-none}"
curl -sf "$URL/api/sessions" >"$OUT/sessions.json" || fail "sessions"
n=$(jq '.sessions | length' "$OUT/sessions.json")
[ "$n" -eq 6 ] || fail "$n sessions held (cap 6)"
[ "$(jq '[.sessions[] | select(.vehicle_id | startswith("b-"))] | length' "$OUT/sessions.json")" -eq 0 ] ||
  fail "a fleet B vehicle holds a session"
wait "$SIM" || fail "fleet A (under the cap) failed: $(tail -3 "$OUT/sim_a.err")"
SIM=
grep -q "open refused (session_limit)" "$OUT/server.log" || fail "no log line for the refusals"
kill -INT "$SP"
wait "$SP" || fail "server exit status $?"
echo "ok: cap 6: fleet A (6) tracked to the end, fleet B (4) refused: $refused refusals counted ($DDS)"

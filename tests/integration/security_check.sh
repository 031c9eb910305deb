#!/bin/sh
# DDS Security end to end: a secured terraloc-server and a secured 3-vehicle
# fleet track correctly; while they run, an unauthenticated participant, one
# whose certificate comes from another CA, and a genuine operator identity
# posing as a vehicle all try to open a session, inject attitude samples and
# read estimates. The server's API and counters must show no trace of them,
# and none may receive an estimate. Then the operator identity may command
# (ctl ack), a vehicle identity may not.
# Usage: security_check.sh SERVER_BIN TERRALOC_BIN INTRUDER_BIN SECURITY_INIT SERVER_DDS CLIENT_DDS DOMAIN PORT OUTDIR [SERVER_ID]
# SERVER_ID (default server): the server's identity name; a Cyclone server with
# Fast DDS peers needs one whose GUID prefix sorts below theirs (deploy/security/README.md).
set -u
SERVER=$1 CLI=$2 INTRUDER=$3 INIT=$4 SDDS=$5 CDDS=$6 DOMAIN=$7 PORT=$8 OUT=$9 SERVER_ID=${10:-server}
rm -rf "$OUT"; mkdir -p "$OUT"
URL=http://127.0.0.1:$PORT
SP= SIM=
fail() { echo "FAIL: $*"; [ -n "$SP" ] && kill -INT "$SP" 2>/dev/null; exit 1; }
"$INIT" --out "$OUT/pki" --server "$SERVER_ID" >"$OUT/init.log" 2>&1 || fail "security-init: $(tail -1 "$OUT/init.log")"
"$INIT" --out "$OUT/foreign" --org intruders >>"$OUT/init.log" 2>&1 || fail "security-init (other CA)"

"$SERVER" --dds "$SDDS" --domain "$DOMAIN" --http-port "$PORT" --inactivity-timeout 60 \
  --security-dir "$OUT/pki" --identity "$SERVER_ID" >"$OUT/server.log" 2>&1 &
SP=$!
for i in $(seq 1 50); do curl -sf "$URL/readyz" >/dev/null && break; sleep 0.1; done
grep -q "secured" "$OUT/server.log" || fail "server not secured: $(tail -2 "$OUT/server.log")"

# Intruders (client vendor), 9 s each, started before the fleet.
"$INTRUDER" --dds "$CDDS" --domain "$DOMAIN" --id intruder-plain --seconds 9 >"$OUT/intruder-plain.txt" 2>"$OUT/intruder-plain.err" &
I1=$!
"$INTRUDER" --dds "$CDDS" --domain "$DOMAIN" --id intruder-foreign --seconds 9 \
  --security-dir "$OUT/foreign" --identity vehicle >"$OUT/intruder-foreign.txt" 2>"$OUT/intruder-foreign.err" &
I2=$!
"$INTRUDER" --dds "$CDDS" --domain "$DOMAIN" --id intruder-operator --seconds 9 \
  --security-dir "$OUT/pki" --identity operator >"$OUT/intruder-operator.txt" 2>"$OUT/intruder-operator.err" &
I3=$!

"$CLI" sim --vehicles 3 --duration 6 --dds "$CDDS" --domain "$DOMAIN" --security-dir "$OUT/pki" --identity vehicle \
  --connect-timeout 30 --json >"$OUT/sim.json" 2>"$OUT/sim.err" || fail "secured sim: $(tail -1 "$OUT/sim.err")"
wait $I1 $I2 $I3

# The fleet: every sample answered, tracking to within metres.
jq -e '(.vehicles | length == 3) and (.vehicles | all(.published == 600 and .answered == .published))
       and (.sensors | all(.rms_error_m < 5))' "$OUT/sim.json" >/dev/null \
  || fail "secured fleet did not track: $(jq -c '.vehicles | map({id, published, answered, rms_error_m})' "$OUT/sim.json")"

# The operator identity may command: the command reaches the server and is acknowledged.
CTL="$CLI ctl --dds $CDDS --domain $DOMAIN --url $URL --timeout 15 --security-dir $OUT/pki"
$CTL --identity operator sessions close no-such-vehicle --json >"$OUT/ctl-operator.json" 2>"$OUT/ctl-operator.err"
# (Fast DDS logs its errors on stdout, also at teardown: take the JSON line.)
grep '^{' "$OUT/ctl-operator.json" | tail -1 | jq -e '.ok == false and (.error | test("unknown"))' >/dev/null \
  || fail "operator command not acknowledged: $(cat "$OUT/ctl-operator.json" "$OUT/ctl-operator.err")"
# A vehicle identity may not: its participant is refused the command topic.
$CTL --identity vehicle sessions close no-such-vehicle --json >"$OUT/ctl-vehicle.json" 2>"$OUT/ctl-vehicle.err" \
  && fail "vehicle identity sent an operator command"
grep -qi "not allowed\|permission" "$OUT/ctl-vehicle.err" || fail "vehicle ctl error: $(cat "$OUT/ctl-vehicle.err")"

# The intruders: nothing received, nothing accepted.
for who in plain foreign operator; do
  r=$(cat "$OUT/intruder-$who.txt")
  echo "intruder-$who: $r"
  echo "$r" | grep -q "estimates 0 " || fail "intruder-$who received estimates: $r"
  code=$(curl -s -o /dev/null -w '%{http_code}' "$URL/api/sessions/intruder-$who")
  [ "$code" = 404 ] || fail "intruder-$who has a session on the server (HTTP $code)"
done
curl -sf "$URL/metrics" >"$OUT/metrics.txt" || fail "metrics"
total=$(awk '/^terraloc_samples_total\{/ {s+=$2} END {print s+0}' "$OUT/metrics.txt")
published=$(jq '[.vehicles[].published] | add' "$OUT/sim.json")
[ "$total" -eq "$published" ] || fail "server counted $total samples, the fleet published $published"
kill -INT $SP; wait $SP || fail "server exit status"
SP=
grep -q "sessions opened 3," "$OUT/server.log" || fail "sessions other than the fleet's: $(grep final: "$OUT/server.log")"
grep -q "no session 0," "$OUT/server.log" || fail "samples without a session: $(grep final: "$OUT/server.log")"
echo "ok: secured $SDDS server, $CDDS clients: fleet tracked ($published samples, all answered); intruders kept out"

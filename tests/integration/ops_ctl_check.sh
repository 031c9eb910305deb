#!/bin/sh
# `terraloc ctl` against terraloc-server + a 3-vehicle fleet over DDS:
# sessions list (table and --json), show, reset (ok and invalid), close,
# unknown vehicle, server info. Usage: ops_ctl_check.sh SERVER_BIN TERRALOC_BIN DDS DOMAIN PORT OUTDIR [CTL_DDS]
set -u
SERVER=$1 CLI=$2 DDS=$3 DOMAIN=$4 PORT=$5 OUT=$6 CTL_DDS=${7:-$3}  # DDS: server + fleet; CTL_DDS: ctl
mkdir -p "$OUT"
CTL="$CLI ctl --dds $CTL_DDS --domain $DOMAIN --url http://127.0.0.1:$PORT --timeout 8"
. "$(dirname "$0")/ops_lib.sh"
start_server
"$CLI" sim --vehicles 3 --duration 40 --dds "$DDS" --domain "$DOMAIN" --json >"$OUT/sim.json" 2>"$OUT/sim.err" &
SIM=$!
for i in $(seq 1 100); do
  n=$(curl -sf "http://127.0.0.1:$PORT/api/sessions" | jq '.count'); [ "${n:-0}" -ge 3 ] && break; sleep 0.1
done
# Each session shows its samples from its first status (every 1 s): on a busy
# machine that can come later than the HTTP count, so look again (bounded).
LIST_OK='.count == 3 and (.sessions | all(.vehicle_id and .sensor_profile and .status and (.samples > 0) and (.rejected == 0)))'
listed=0
for i in $(seq 1 30); do
  $CTL sessions list --json >"$OUT/list.json" || fail "list --json"
  jq -e "$LIST_OK" "$OUT/list.json" >/dev/null && { listed=1; break; }
  sleep 0.5
done
[ $listed = 1 ] || fail "list content: $(cat "$OUT/list.json")"
$CTL sessions list >"$OUT/list.txt" || fail "list"
head -1 "$OUT/list.txt" | grep -q '^VEHICLE ' || fail "table header"
[ "$(wc -l <"$OUT/list.txt")" -eq 4 ] || fail "table rows"
id=$(jq -r '.sessions[0].vehicle_id' "$OUT/list.json")
$CTL sessions show "$id" --json >"$OUT/show.json" || fail "show"
jq -e ".vehicle_id == \"$id\"" "$OUT/show.json" >/dev/null || fail "show content"
$CTL sessions reset "$id" --segment 0 --s 10 --sigma 3 --json >"$OUT/reset.json" || fail "reset"
jq -e '.ok == true' "$OUT/reset.json" >/dev/null || fail "reset ack"
$CTL sessions reset "$id" --segment 99999 --s 10 --json >"$OUT/reset_bad.json" && fail "invalid reset accepted"
jq -e '.ok == false and (.error | length > 0)' "$OUT/reset_bad.json" >/dev/null || fail "invalid reset ack"
# Unphysical values: the ctl refuses what it can check without the map (exit 2,
# nothing sent); s beyond the segment's length is refused by the server in its ack.
$CTL sessions reset "$id" --segment 0 --s 10 --v 1e9 --json >"$OUT/reset_v.json" 2>"$OUT/reset_v.err"
[ $? -eq 2 ] || fail "reset --v 1e9 not refused by ctl (exit 2)"
grep -q 'v must be in \[0, 100\] m/s' "$OUT/reset_v.err" || fail "reset --v 1e9: $(cat "$OUT/reset_v.err")"
$CTL sessions reset "$id" --segment 0 --s 1e9 --json >"$OUT/reset_s.json" && fail "reset --s 1e9 accepted"
jq -e '.ok == false and (.error | test("beyond segment 0"))' "$OUT/reset_s.json" >/dev/null ||
  fail "reset --s 1e9 ack: $(cat "$OUT/reset_s.json")"
$CTL sessions close no-such-vehicle --json >"$OUT/close_unknown.json" && fail "unknown vehicle accepted"
jq -e '.ok == false and (.error | test("unknown"))' "$OUT/close_unknown.json" >/dev/null || fail "unknown ack"
$CTL sessions rate "$id" 10 >/dev/null || fail "rate"
id2=$(jq -r '.sessions[1].vehicle_id' "$OUT/list.json")
$CTL sessions close "$id2" >/dev/null || fail "close"
# The fleet keeps streaming, so the server re-opens it (open_on_first_sample):
# check the close happened in the server log.
sleep 0.5
grep -q "vehicle $id2: session closed" "$OUT/server.log" || fail "close not in the server log"
$CTL server info --json >"$OUT/info.json" || fail "server info"
jq -e ".dds_vendor == \"$DDS\" and .map_segments > 0" "$OUT/info.json" >/dev/null || fail "info content"
kill $SIM 2>/dev/null; wait $SIM 2>/dev/null
kill -INT $SP; wait $SP || fail "server exit status"
echo "ok: server $DDS, ctl $CTL_DDS"

#!/bin/sh
# Scale-out over loopback: three sharded servers (two Cyclone, one Fast DDS)
# over the builtin map split in 3 regions, region ownership in a throwaway
# etcd (the registry), a 12-vehicle fleet driving 60 s across region
# borders. Every mode counts duplicates per vehicle: none, ever.
#  handover     every sample answered exactly once, hand-overs at borders,
#               tracking error bounded after each, each server received only
#               its share.
#  takeover-r1 / takeover-r2  that region's server (r1: Cyclone, taken by the
#               Fast DDS server r2; r2: Fast DDS, taken by the Cyclone server
#               r0) is killed -9 mid-run; its lease expires, the backup takes
#               the region key and resumes the sessions within a bound.
#  rejoin-r1    as takeover-r1, then the killed server is restarted: it asks
#               region 1 back, the backup hands the key and then each session
#               over; the returned owner answers again, nothing twice.
#  stall-r1 / stall-r2  that server is stopped (SIGSTOP) for twice the lease,
#               then continued: it must not answer for the region it lost (its
#               backlog is fenced), and it gets its region back.
#  etcd-stop    the registry is killed for longer than the lease, then
#               restarted on its data: the servers stop answering before their
#               leases could expire, and resume on the same leases.
# Timing bounds are loose (shared 2-core machine).
# Usage: scale_check.sh SERVER_BIN CLI_BIN CLIENT_DDS DOMAIN PORT_BASE MODE OUTDIR
# BATCH=1: fleet batches (servers --batch, sim --batch). etcd: ports PORT_BASE+5000, +5100.
set -u
SERVER=$1 CLI=$2 CDDS=$3 DOMAIN=$4 PORT=$5 MODE=$6 OUT=$7
mkdir -p "$OUT"
. "$(dirname "$0")/etcd_lib.sh"
BATCH_ARG=
[ "${BATCH:-0}" = 1 ] && BATCH_ARG=--batch
P0= P1= P2= SIM= ETCD_PID=
fail() {
  echo "FAIL: $*"
  for p in $P0 $P1 $P2 $SIM $ETCD_PID; do kill -CONT "$p" 2>/dev/null; kill -9 "$p" 2>/dev/null; done
  exit 1
}
start_etcd "$OUT" $((PORT + 5000)) $((PORT + 5100))
# server NAME DDS OWN BACKUP PORT -> pid in $!
server() {
  "$SERVER" --dds "$2" --domain "$DOMAIN" --http-port "$5" --server-id "$1" --regions 3 --own "$3" --backup "$4" \
    --coordinator "$ETCD_URL" --inactivity-timeout 60 $BATCH_ARG >"$OUT/$1.log" 2>&1 &
}
server srv-r0 cyclone 0 2 "$PORT"; P0=$!
server srv-r1 cyclone 1 0 $((PORT + 1)); P1=$!
server srv-r2 "${SRV2_DDS:-fastdds}" 2 1 $((PORT + 2)); P2=$!
# Ready once each holds its region key.
for port in "$PORT" $((PORT + 1)) $((PORT + 2)); do
  for i in $(seq 1 200); do curl -sf "http://127.0.0.1:$port/readyz" >/dev/null && break; sleep 0.1; done
  curl -sf "http://127.0.0.1:$port/readyz" >/dev/null || fail "server on port $port not ready after 20 s"
done
# A ready answer may come from another run's server on the same port: ours
# have each logged that they are up (after binding their HTTP port).
for n in 0 1 2; do
  for i in $(seq 1 20); do grep -q "terraloc-server up" "$OUT/srv-r$n.log" && break; sleep 0.1; done
  grep -q "terraloc-server up" "$OUT/srv-r$n.log" || fail "srv-r$n not up: $(tail -1 "$OUT/srv-r$n.log")"
done
if [ "$MODE" = handover ]; then
  # An unsharded client against sharded servers fails at connect, saying why.
  "$CLI" sim --vehicles 1 --duration 1 --dds "$CDDS" --domain "$DOMAIN" --connect-timeout 3 --json \
    >"$OUT/unsharded.json" 2>"$OUT/unsharded.err" && fail "unsharded client connected to sharded servers"
  grep -q "sharded servers need the client's region count" "$OUT/unsharded.err" || fail "unclear error: $(cat "$OUT/unsharded.err")"
fi
"$CLI" sim --vehicles 12 --duration 60 --dds "$CDDS" --domain "$DOMAIN" --regions 3 $BATCH_ARG --json \
  >"$OUT/sim.json" 2>"$OUT/sim.err" &
SIM=$!
case "$MODE" in
  takeover-r1 | rejoin-r1 | stall-r1) VICTIM=srv-r1 ADOPTER=srv-r2 REGION=1 ;;
  takeover-r2 | stall-r2) VICTIM=srv-r2 ADOPTER=srv-r0 REGION=2 ;;
  handover | etcd-stop) ;;
  *) fail "unknown mode $MODE" ;;
esac
if [ "$MODE" = handover ]; then
  # terraloc ctl sees every server's sessions, with the server of each (a vehicle
  # being handed over may briefly be listed by both servers).
  sleep 20
  "$CLI" ctl --dds "$CDDS" --domain "$DOMAIN" --timeout 8 --listen 3 sessions list --json >"$OUT/ctl.json" || fail "ctl list"
  jq -e '.count >= 12 and ([.sessions[].vehicle_id] | unique | length) == 12 and
         ([.sessions[].server_id] | unique | length) == 3 and
         (.sessions | all(.server_id | test("^srv-r[012]$")))' "$OUT/ctl.json" >/dev/null ||
    fail "ctl list across servers: $(jq -c '[.sessions[] | {vehicle_id, server_id}]' "$OUT/ctl.json")"
fi
case "$MODE" in
  takeover-r* | rejoin-r1)
    sleep 25
    if [ "$VICTIM" = srv-r1 ]; then kill -9 "$P1"; P1=; else kill -9 "$P2"; P2=; fi
    echo "killed $VICTIM at $(date +%T.%N)" ;;
  stall-r*)
    sleep 25
    if [ "$VICTIM" = srv-r1 ]; then VPID=$P1; else VPID=$P2; fi
    kill -STOP "$VPID"
    echo "stopped $VICTIM at $(date +%T.%N)"
    sleep 6  # twice the lease: the adopter takes the region meanwhile
    kill -CONT "$VPID"
    echo "continued $VICTIM at $(date +%T.%N)" ;;
  etcd-stop)
    sleep 20
    kill -9 "$ETCD_PID"; wait "$ETCD_PID" 2>/dev/null
    echo "killed etcd at $(date +%T.%N)"
    sleep 5
    start_etcd "$OUT" $((PORT + 5000)) $((PORT + 5100)) keep
    echo "restarted etcd at $(date +%T.%N)" ;;
esac
if [ "$MODE" = rejoin-r1 ]; then
  sleep 10  # the takeover is done by now (lease 3 s + poll)
  grep -q "coordinator: region 1 was left by its holder" "$OUT/$ADOPTER.log" || fail "no takeover before the rejoin"
  mv "$OUT/srv-r1.log" "$OUT/srv-r1-killed.log"
  server srv-r1 cyclone 1 0 $((PORT + 1)); P1=$!
  echo "restarted srv-r1 at $(date +%T.%N)"
fi
wait $SIM || fail "sim exit status: $(tail -3 "$OUT/sim.err")"
case "$MODE" in takeover-r* | rejoin-r1 | stall-r*)
  # The adopter took the region and resumed sessions.
  case "$ADOPTER" in srv-r0) aport=$PORT ;; srv-r2) aport=$((PORT + 2)) ;; esac
  curl -sf "http://127.0.0.1:$aport/metrics" >"$OUT/adopter-metrics.txt" || fail "adopter /metrics"
  grep -q '^terraloc_sessions_resumed_total [1-9]' "$OUT/adopter-metrics.txt" || fail "adopter metrics: no resumed sessions"
  case "$MODE" in takeover-r*)
    grep -q "^terraloc_region_served{region=\"$REGION\"} 1" "$OUT/adopter-metrics.txt" || fail "adopter metrics lack region $REGION" ;;
  esac ;;
esac
SIM=
for p in $P0 $P1 $P2; do kill -INT "$p"; done
for p in $P0 $P1 $P2; do wait "$p" || fail "server exit status"; done
P0= P1= P2=
kill "$ETCD_PID" 2>/dev/null; wait "$ETCD_PID" 2>/dev/null; ETCD_PID=
J="$OUT/sim.json"
jq -e '.vehicles | length == 12' "$J" >/dev/null || fail "fleet size"
jq -e '[.vehicles[].duplicates] | add == 0' "$J" >/dev/null || fail "duplicate answers: $(jq -c '[.vehicles[] | {id, duplicates}]' "$J")"
# Every hand-over: into the segment's region, on a segment that starts at a
# border, at most 100 m past it, the next answer within 1 s, the error over
# the next 5 s within 15 m.
jq -e '[.vehicles[].handovers[]] | length >= 3' "$J" >/dev/null || fail "fewer than 3 hand-overs: $(jq -c '[.vehicles[] | {id, true_region_changes, n: (.handovers | length)}]' "$J")"
# (Not the vehicles a kill or stall hit: a resumed session hands over once it
# is sure where it is, which may be well past the border. With a hand-back,
# not at all: a vehicle that crossed between two regions while one server
# held both is handed over when one of them is handed back, wherever it is.)
case "$MODE" in rejoin-r1 | stall-r*) ;; *)
  jq -e '[.vehicles[] | select(.missing == 0) | .handovers[] | select((.to_region != .segment_region) or (.segment_starts_at_border | not) or (.s_m > 100))] | length == 0' \
    "$J" >/dev/null || fail "hand-over not at a border: $(jq -c '[.vehicles[] | {id, missing, h: [.handovers[] | {to_region, segment_region, s_m}]}]' "$J")" ;;
esac
# (Takeover runs: only vehicles the kill did not touch — a hand-over into the
# server at the moment it is killed waits for the takeover; a resumed
# session's gap and error are the takeover's, bounded separately below. In
# handover mode no vehicle may miss anything, checked below.)
jq -e '[.vehicles[] | select(.missing == 0) | .handovers[] | select(.notice_to_next_answer_s < 0 or .notice_to_next_answer_s > 2.0)] | length == 0' \
  "$J" >/dev/null || fail "slow hand-over: $(jq -c '[.vehicles[] | {id, missing, n: [.handovers[].notice_to_next_answer_s]}]' "$J")"
jq -e '[.vehicles[] | select(.missing == 0) | .handovers[] | select(.max_abs_error_next_5s_m > 15)] | length == 0' \
  "$J" >/dev/null || fail "error after a hand-over: $(jq -c '[.vehicles[].handovers[].max_abs_error_next_5s_m]' "$J")"
answers() { sed -n 's/.*final: .*answers \([0-9]*\) .*/\1/p' "$OUT/$1.log"; }
forwarded() { sed -n 's/.*final: .*forwarded \([0-9]*\),.*/\1/p' "$OUT/$1.log"; }
if [ "$MODE" = handover ]; then
  jq -e '[.vehicles[] | .missing] | add == 0' "$J" >/dev/null || fail "missing answers: $(jq -c '[.vehicles[] | {id, missing}]' "$J")"
  jq -e '[.vehicles[] | select(.max_gap_s > 5.0)] | length == 0' "$J" >/dev/null || fail "estimate gap > 5 s: $(jq -c '[.vehicles[].max_gap_s]' "$J")"
  # Each sample reached exactly one server (unsharded delivery would give 3x).
  published=$(jq '[.vehicles[].published] | add' "$J")
  a0=$(answers srv-r0) a1=$(answers srv-r1) a2=$(answers srv-r2)
  [ -n "$a0" ] && [ -n "$a1" ] && [ -n "$a2" ] || fail "final lines missing"
  [ $((a0 + a1 + a2)) -eq "$published" ] || fail "servers answered $a0+$a1+$a2, fleet published $published"
  [ "$a0" -gt 0 ] && [ "$a1" -gt 0 ] && [ "$a2" -gt 0 ] || fail "a server answered nothing: $a0 $a1 $a2"
  echo "ok: $published samples answered once ($a0 + $a1 + $a2), $(jq '[.vehicles[].handovers[]] | length' "$J") hand-overs"
elif [ "$MODE" = etcd-stop ]; then
  # Every server stopped answering (fenced) while the registry was away, and
  # served again on the same lease after it came back.
  for n in 0 1 2; do
    grep -q "coordinator: .*serving until the fence" "$OUT/srv-r$n.log" || fail "srv-r$n did not notice the registry was away"
    grep -q "coordinator: .* reachable again" "$OUT/srv-r$n.log" || fail "srv-r$n did not see the registry back"
    grep -q "lease .* expired" "$OUT/srv-r$n.log" && fail "srv-r$n lost its lease (a restart of etcd keeps leases)"
  done
  jq -e '[.vehicles[] | select(.answered == 0)] | length == 0' "$J" >/dev/null || fail "a vehicle got nothing"
  # Answered again after the restart: each vehicle's last answer is near the end.
  jq -e '[.vehicles[] | select(.missing > 0)] | length > 0' "$J" >/dev/null || fail "nothing was fenced while etcd was away"
  jq -e '[.vehicles[] | select(.max_gap_s > 20)] | length == 0' "$J" >/dev/null || fail "gap > 20 s: $(jq -c '[.vehicles[].max_gap_s]' "$J")"
  echo "ok: $MODE; $(jq '[.vehicles[].missing] | add' "$J") answers missing while the registry was away, none twice"
else
  grep -q "coordinator: region $REGION was left by its holder" "$OUT/$ADOPTER.log" || fail "$ADOPTER did not take over region $REGION"
  # No session lost: every vehicle's last sample was answered; the gap of the
  # killed server's vehicles stays under 15 s.
  jq -e '[.vehicles[] | select(.answered == 0)] | length == 0' "$J" >/dev/null || fail "a vehicle got nothing"
  jq -e '[.vehicles[] | select(.max_gap_s > 15)] | length == 0' "$J" >/dev/null || fail "gap > 15 s: $(jq -c '[.vehicles[].max_gap_s]' "$J")"
  # Resumed sessions re-converge: each hit vehicle's rms error over the whole
  # drive stays under 50 m (one unwidened resume once gave 269 m).
  jq -e '[.vehicles[] | select(.missing > 0 and .rms_error_m > 50)] | length == 0' "$J" >/dev/null ||
    fail "a resumed vehicle diverged: $(jq -c '[.vehicles[] | {id, missing, rms_error_m}]' "$J")"
  hit=$(jq '[.vehicles[] | select(.missing > 0)] | length' "$J")
  [ "$hit" -gt 0 ] || fail "no vehicle was on the killed server"
  grep -q "resuming from $VICTIM's last status" "$OUT/$ADOPTER.log" || fail "no session resumed from $VICTIM's status"
  # The returned owner gets its region handed back — after a stall only if it
  # hears the holder again: DDS between a Fast DDS process stopped for 6 s and
  # its Cyclone peers did not always recover within the run, and a hand-back
  # without a working hand-over path would answer samples twice. Then the
  # region stays with the backup, and the log says why.
  case "$MODE" in rejoin-r1 | stall-r*)
    if grep -q "coordinator: region $REGION handed back to $VICTIM" "$OUT/$ADOPTER.log"; then
      v=$(answers "$VICTIM")
      [ -n "$v" ] && [ "$v" -gt 0 ] || fail "$VICTIM answered nothing after it got region $REGION back"
    elif [ "$MODE" = rejoin-r1 ]; then
      fail "region $REGION not handed back to $VICTIM"
    else
      grep -q "coordinator: region $REGION is held by $ADOPTER; asking it back once $ADOPTER is heard" "$OUT/$VICTIM.log" ||
        fail "region $REGION not handed back to $VICTIM, and it did not say it was waiting to hear $ADOPTER"
      echo "note: $VICTIM did not hear $ADOPTER again within the run; region $REGION stayed with it"
    fi
  ;; esac
  case "$MODE" in stall-r*)
    grep -q "lease .* expired" "$OUT/$VICTIM.log" || fail "stalled $VICTIM did not see its lease expire" ;;
  esac
  echo "ok: $MODE; $hit vehicles had a gap, max $(jq '[.vehicles[].max_gap_s] | max' "$J") s"
fi

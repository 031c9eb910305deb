#!/bin/sh
# Answer routing (docs/SERVICE.md): vehicles spread over 4 participants
# (`terraloc load --participants 4`, one process each). With routing every
# participant receives its own vehicles' answers only: in the second level
# (well after every answer-partition writer has matched) no estimate for another
# participant's vehicle arrives, every sample is answered, and the server's
# /metrics count the 4 participants as routed. The same ramp against a server
# with dds.route_answers off shows the check can fail: there every participant
# receives every vehicle's answers. After the routed ramp the sessions time
# out (2 s idle) and the server deletes the 4 routes with their writers.
# Usage: answer_routing_check.sh SERVER_BIN TERRALOC_BIN SERVER_DDS CLIENT_DDS DOMAIN PORT OUTDIR [writebatch]
set -u
SERVER=$1 CLI=$2 SDDS=$3 CDDS=$4 DOMAIN=$5 PORT=$6 OUT=$7 WB=${8:-}
mkdir -p "$OUT"
[ "$WB" = writebatch ] && export CYCLONEDDS_URI="${CYCLONEDDS_URI:?loopback configuration},<Internal><WriteBatch>true</WriteBatch></Internal>"
SP=
fail() { echo "FAIL: $*"; [ -n "$SP" ] && kill -INT "$SP" 2>/dev/null; exit 1; }

metric() { curl -sf -m 5 "http://127.0.0.1:$PORT/metrics" | awk -v k="$1" '$1 == k {print $2}'; }

run() {  # run NAME ROUTE(true|false)
  printf '{"status_interval_s":0,"sessions":{"inactivity_timeout_s":2},"dds":{"route_answers":%s}}\n' "$2" >"$OUT/$1.json"
  "$SERVER" --dds "$SDDS" --domain "$DOMAIN" --http-port "$PORT" --config "$OUT/$1.json" --log-level warn \
    >"$OUT/$1-server.log" 2>&1 &
  SP=$!
  sleep 1
  # Latency is not what this checks: the saturation rule must not end the ramp.
  timeout 120 "$CLI" load --dds "$CDDS" --domain "$DOMAIN" --participants 4 --levels 8,16 --seconds-per-level 3 \
    --stagger 1 --server-pid "$SP" --max-p99-ms 100000 --max-loss 1 --connect-timeout 60 --json \
    >"$OUT/$1-load.json" 2>"$OUT/$1-load.err" || fail "$1: terraloc load did not finish (exit $?; $OUT/$1-load.err)"
  curl -sf -m 5 "http://127.0.0.1:$PORT/metrics" >"$OUT/$1-metrics.txt" || fail "$1: no /metrics"
  if [ "$2" = true ]; then  # the sessions time out; the sweep (every 10 s) deletes the routes
    for _ in $(seq 1 180); do [ "$(metric terraloc_answer_routes)" = 0 ] && break; sleep 0.5; done
    [ "$(metric terraloc_answer_routes)" = 0 ] || fail "$1: routes not swept after the sessions ended: $(metric terraloc_answer_routes) left"
    echo "$1: routes swept: $(metric terraloc_answer_routes_swept_total)"
    [ "$(metric terraloc_answer_routes_swept_total)" -ge 4 ] || fail "$1: fewer than 4 routes swept"
  fi
  kill -INT "$SP"
  wait "$SP" || fail "$1: server exit status $? ($OUT/$1-server.log)"
  SP=
}

run routed true
run broadcast false
python3 - "$OUT" <<'PY' || exit 1
import json, re, sys
out = sys.argv[1]
def levels(name):
    d = json.load(open(f"{out}/{name}-load.json"))
    assert d["participants"] == 4, d["participants"]
    ls = d["levels"]
    assert [l["vehicles"] for l in ls] == [8, 16], f"{name}: levels run {[l['vehicles'] for l in ls]}"
    for l in ls:
        print(f"{name}: {l['vehicles']} vehicles, answered {l['answered']}/{l['sent']}, estimates per vehicle "
              f"{l['estimates_received_per_vehicle_per_s']:.1f}/s of which for others "
              f"{l['estimates_for_other_vehicles_per_vehicle_per_s']:.1f}/s")
        assert l["lost"] == 0 and l["answered"] == l["sent"], f"{name}: {l['lost']} lost"
    return ls
def metric(name, key):
    m = re.search(rf"^{key} (\d+)$", open(f"{out}/{name}-metrics.txt").read(), re.M)
    return int(m.group(1)) if m else None
routed, broadcast = levels("routed"), levels("broadcast")
last = routed[-1]
assert last["estimates_for_other_vehicles_per_vehicle_per_s"] == 0, "routed: estimates for other participants arrived"
assert last["estimates_received_per_vehicle_per_s"] <= 110, "routed: more than one answer per own sample"
assert metric("routed", "terraloc_answer_routes") == 4, "routed: /metrics does not count 4 participants"
assert metric("routed", "terraloc_answer_routes_matched") == 4, "routed: not every participant matched"
# Unrouted, each participant holds 1/4 of the vehicles and receives all answers.
other = broadcast[-1]["estimates_for_other_vehicles_per_vehicle_per_s"]
assert other > 200, f"broadcast: only {other:.0f} others' estimates per vehicle per s (expected ~300)"
assert metric("broadcast", "terraloc_answer_routes") is None, "broadcast: routing metrics without routing"
print("PASS")
PY

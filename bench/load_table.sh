#!/usr/bin/env bash
# Service load table: for each DDS vendor, starts terraloc-server on loopback,
# ramps `terraloc load` through the vehicle levels, measures idle-session
# memory, and runs ddsperf for the physical reference; writes JSON + markdown.
# Bounded: every step has a count and a time limit (whole script < 10 min).
#
#   bench/load_table.sh [BUILD_DIR] [OUT_DIR]
#   LEVELS=50,100,200,500,1000,2000 SECONDS_PER_LEVEL=5 IDLE_SESSIONS=100000 IDLE_LIMIT_S=90 IDLE_SETTLE_S=8
#   VENDORS="cyclone cyclone-batch fastdds"   (cyclone-batch: Cyclone with
#   <Internal><WriteBatch>true</WriteBatch></Internal> on server and client,
#   both flushing after each burst; cyclone-batch-whc: also the writer-cache
#   watermarks of WHC_XML; their idle-session runs are skipped: same memory)
#   SERVER_WORKERS=2   the server's sessions.workers
#   BATCH=1            fleet batches for every ramp (server dds.batch, load --batch);
#   or per vendor with the suffix -fleet, e.g. VENDORS="cyclone-batch cyclone-batch-fleet fastdds-fleet"
#   (fleet ramps skip the idle-session run: opens are per vehicle either way)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
source "$ROOT/bench/lib.sh"
BUILD=${1:-$ROOT/build}
OUT=${2:-$ROOT/out/load}
LEVELS=${LEVELS:-50,100,200,500,1000,2000}
SECONDS_PER_LEVEL=${SECONDS_PER_LEVEL:-5}
IDLE_SESSIONS=${IDLE_SESSIONS:-100000}
IDLE_LIMIT_S=${IDLE_LIMIT_S:-90}
IDLE_SETTLE_S=${IDLE_SETTLE_S:-8}  # RSS read again this long after the last open
VENDORS=${VENDORS:-cyclone cyclone-batch fastdds}
SERVER_WORKERS=${SERVER_WORKERS:-2}
WHC_XML=${WHC_XML:-<Internal><Watermarks><WhcHigh>20MB</WhcHigh><WhcHighInit>2MB</WhcHighInit></Watermarks></Internal>}
DOMAIN_BASE=${DOMAIN_BASE:-71}
mkdir -p "$OUT"
CYCLONE_BASE=file://$ROOT/deploy/dds/cyclone-loopback.xml
export CYCLONEDDS_URI=$CYCLONE_BASE
export FASTRTPS_DEFAULT_PROFILES_FILE=$ROOT/deploy/dds/fastdds-loopback.xml
SERVER=$BUILD/bin/terraloc-server
LOAD=$BUILD/bin/terraloc
SRV_PID=
cleanup() { if [[ -n $SRV_PID ]] && kill -0 "$SRV_PID" 2>/dev/null; then kill -INT "$SRV_PID"; sleep 2; kill -KILL "$SRV_PID" 2>/dev/null || true; fi; }
trap cleanup EXIT

# Server configuration: enough writer instances for the fleet, no idle expiry.
CFG=$OUT/server-config.json
cat > "$CFG" <<JSON
{ "status_interval_s": 0,
  "dds": { "writer_max_instances": 110000 },
  "sessions": { "inactivity_timeout_s": 0, "workers": $SERVER_WORKERS } }
JSON

CFG_FLEET=$OUT/server-config-fleet.json
sed 's/"writer_max_instances": 110000/"writer_max_instances": 110000, "batch": true/' "$CFG" > "$CFG_FLEET"

start_server() {  # vendor domain log [config]
  "$SERVER" --dds "$1" --domain "$2" --config "${4:-$CFG}" --log-level warn > "$3" 2>&1 &
  SRV_PID=$!
  sleep 1
}
stop_server() {
  stop_pid "$SRV_PID" 100
  SRV_PID=
}

d=$DOMAIN_BASE
RAN=()  # the names the runs were recorded under (BATCH=1 appends -fleet)
for v in $VENDORS; do
  dds=${v%%-*}
  fleet=${BATCH:-0}
  [[ $v == *-fleet ]] && fleet=1
  cfg=$CFG
  fleet_args=()
  if [[ $fleet == 1 ]]; then
    cfg=$CFG_FLEET
    fleet_args=(--batch)
    [[ $v == *-fleet ]] || v=$v-fleet
  fi
  RAN+=("$v")
  if [[ ${v%-fleet} == *-batch ]]; then
    export CYCLONEDDS_URI="$CYCLONE_BASE,<Internal><WriteBatch>true</WriteBatch></Internal>"
  elif [[ ${v%-fleet} == *-batch-whc ]]; then
    export CYCLONEDDS_URI="$CYCLONE_BASE,<Internal><WriteBatch>true</WriteBatch></Internal>,$WHC_XML"
  else
    export CYCLONEDDS_URI=$CYCLONE_BASE
  fi
  echo "== $v: load ramp (levels $LEVELS, ${SECONDS_PER_LEVEL} s each)" >&2
  start_server "$dds" "$d" "$OUT/server-$v-ramp.log" "$cfg"
  timeout 150 "$LOAD" load --dds "$dds" --domain "$d" --levels "$LEVELS" --seconds-per-level "$SECONDS_PER_LEVEL" \
    --server-pid "$SRV_PID" --writer-max-instances 110000 "${fleet_args[@]}" --json > "$OUT/load-$v.json" \
    || echo "load $v failed: $?" >&2
  stop_server
  d=$((d + 1))
  [[ $v == *-batch || $v == *-batch-whc || $v == *-fleet ]] && continue
  echo "== $v: idle sessions (up to $IDLE_SESSIONS, ${IDLE_LIMIT_S} s)" >&2
  start_server "$dds" "$d" "$OUT/server-$v-idle.log"
  timeout $((IDLE_LIMIT_S + IDLE_SETTLE_S + 60)) "$LOAD" load --dds "$dds" --domain "$d" --idle-sessions "$IDLE_SESSIONS" \
    --idle-step 2000 --time-limit "$IDLE_LIMIT_S" --idle-settle "$IDLE_SETTLE_S" --server-pid "$SRV_PID" --writer-max-instances 110000 --json \
    > "$OUT/idle-$v.json" || echo "idle $v failed: $?" >&2
  stop_server
  d=$((d + 1))
done

export CYCLONEDDS_URI=$CYCLONE_BASE
echo "== ddsperf reference (Cyclone, loopback)" >&2
ddsperf_one_way "$d" "$OUT"
d=$((d + 1))
timeout 20 ddsperf -i "$d" -D 12 pong > "$OUT/ddsperf-pong.txt" 2>&1 &
PONG=$!
sleep 1
timeout 20 ddsperf -i "$d" -D 10 ping size 64 > "$OUT/ddsperf-ping.txt" 2>&1 || true
wait "$PONG" || true

python3 - "$OUT" "${RAN[@]}" <<'PY'
import json, re, statistics, sys
out, vendors = sys.argv[1], sys.argv[2:]
sub = open(f"{out}/ddsperf-sub.txt").read()
rates = [float(r) for r in re.findall(r"size 64 total \d+ lost \d+ delta \d+ lost \d+ rate ([0-9.]+) kS/s", sub)]
rates = rates[1:-1] or rates  # drop the ramp-up and the last partial second
ref = statistics.median(rates) * 1000 if rates else None
ping = open(f"{out}/ddsperf-ping.txt").read()
m = re.findall(r"size 64 mean ([0-9.]+)us min [0-9.]+us 50% ([0-9.]+)us 90% [0-9.]+us 99% ([0-9.]+)us", ping)
m = m[1:] or m  # drop the first second
rt = ({"mean_us": statistics.median(float(x[0]) for x in m), "p50_us": statistics.median(float(x[1]) for x in m),
       "p99_us": statistics.median(float(x[2]) for x in m)} if m else None)
table = {"ddsperf_one_way_samples_per_s": ref, "ddsperf_round_trip": rt, "vendors": {}}
md = []
md.append(f"ddsperf reference (Cyclone, 64 B reliable, loopback): one way {ref/1e3 if ref else float('nan'):.0f} k samples/s"
          + (f", round trip p50 {rt['p50_us']:.1f} µs, p99 {rt['p99_us']:.1f} µs" if rt else ""))
md.append("")
md.append("| server | vehicles | offered /s | achieved /s | lost | p50 ms | p99 ms | max ms | server CPU % | server RSS MB | client CPU % | achieved / ddsperf |")
md.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
for v in vendors:
    entry = {}
    try:
        load = json.load(open(f"{out}/load-{v}.json")); entry["load"] = load
        for L in load["levels"]:
            ratio = L["achieved_samples_per_s"] / ref if ref else float("nan")
            lat = L["latency_ms"]
            md.append(f"| {v} | {L['vehicles']} | {L['offered_samples_per_s']:.0f} | {L['achieved_samples_per_s']:.0f} | "
                      f"{L['lost']} ({100*L['loss_fraction']:.2f} %) | {lat['p50']:.2f} | {lat['p99']:.2f} | {lat['max']:.1f} | "
                      f"{L['server_cpu_pct']:.0f} | {L['server_rss_mb']:.1f} | {L['client_cpu_pct']:.0f} | {ratio:.3f} |"
                      + (f" saturated: {L['why_saturated']}" if L["saturated"] else ""))
    except Exception as e:
        md.append(f"| {v} | load run failed: {e} |")
    if v.endswith(("-batch", "-batch-whc", "-fleet")):
        table["vendors"][v] = entry
        continue
    try:
        entry["idle"] = json.load(open(f"{out}/idle-{v}.json"))
    except Exception as e:
        entry["idle"] = {"error": str(e)}
    table["vendors"][v] = entry
md.append("")
md.append("| server | idle sessions held | stop reason | RSS growth per 1,000 idle sessions |")
md.append("|---|---|---|---|")
for v in vendors:
    if v.endswith(("-batch", "-batch-whc", "-fleet")):
        continue
    i = table["vendors"][v]["idle"]
    if "error" in i:
        md.append(f"| {v} | failed: {i['error']} | | |")
    else:
        md.append(f"| {v} | {i['sessions_held']:.0f} | {i['stop_reason']} | {i['rss_growth_kb_per_1000_sessions']:.0f} kB |")
json.dump(table, open(f"{out}/load_table.json", "w"), indent=2)
open(f"{out}/load_table.md", "w").write("\n".join(md) + "\n")
print("\n".join(md))
PY

#!/usr/bin/env bash
# Same-run A/B of the server's vehicle capacity: each case starts a server
# (or the bare echo), ramps `terraloc load` through LEVELS (stopping at the
# first saturated level) and records one JSON per case; then ddsperf for the
# physical reference. Cases run back to back in the order given, so compare
# ratios within one run only. Bounded: every step has a timeout.
#
#   bench/capacity_ab.sh OUT_DIR CASE...
#   CASE = name:server_bin:load_bin:vendor:batch:whc:workers[:coalesce_us[:fleet[:guard]]]
#     server_bin  terraloc-server, or terraloc_bench_dds_echo (bare DDS, no tracker)
#     batch       1: Cyclone <Internal><WriteBatch>true</WriteBatch></Internal> on both sides
#     whc         1: Cyclone <Internal><Watermarks><WhcHigh>... on both sides (WHC_XML)
#     workers     the server's sessions.workers
#     coalesce_us the server's dds.receive_coalesce_us (default 0)
#     fleet       1: fleet batches (server dds.batch, load --batch; not the bare echo);
#                 BATCH=1 sets it for every terraloc-server case
#     guard       0: the server's tracker without its guard particle filter
#                 (tracker.guard false; default 1, the server's default)
#   load_bin's client library is taken from lib/ beside it when that exists
#   (frozen copies of two builds).
#   LEVELS=500,1000,1500,2000 SECONDS_PER_LEVEL=5 DOMAIN_BASE=220 CYCLONE_XML=deploy/dds/cyclone-loopback.xml
#   LOAD_ARGS="--stagger 0"   extra arguments of every case's `terraloc load`
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
source "$ROOT/bench/lib.sh"
OUT=${1:?usage: capacity_ab.sh OUT_DIR CASE...}
shift
LEVELS=${LEVELS:-500,1000,1500,2000}
SECONDS_PER_LEVEL=${SECONDS_PER_LEVEL:-5}
DOMAIN_BASE=${DOMAIN_BASE:-220}
CYCLONE_XML=${CYCLONE_XML:-$ROOT/deploy/dds/cyclone-loopback.xml}
WHC_XML=${WHC_XML:-<Internal><Watermarks><WhcHigh>20MB</WhcHigh><WhcHighInit>2MB</WhcHighInit></Watermarks></Internal>}
mkdir -p "$OUT"
export FASTRTPS_DEFAULT_PROFILES_FILE=$ROOT/deploy/dds/fastdds-loopback.xml
PID=
cleanup() { if [[ -n $PID ]] && kill -0 "$PID" 2>/dev/null; then kill -KILL "$PID"; fi; }
trap cleanup EXIT
d=$DOMAIN_BASE
for c in "$@"; do
  IFS=: read -r name srv load vendor batch whc workers coalesce fleet guard <<< "$c"
  fleet_field=${fleet:-0}
  fleet=${fleet:-${BATCH:-0}}
  [[ $(basename "$srv") == terraloc_bench_dds_echo && $fleet_field != 1 ]] && fleet=0
  fleet_args=()
  [[ $fleet == 1 ]] && fleet_args=(--batch)
  uri=file://$CYCLONE_XML
  [[ $batch == 1 ]] && uri="$uri,<Internal><WriteBatch>true</WriteBatch></Internal>"
  [[ $whc == 1 ]] && uri="$uri,$WHC_XML"
  export CYCLONEDDS_URI=$uri
  cfg=$OUT/cfg-$name.json
  echo "{\"status_interval_s\":0,\"http\":{\"enabled\":false},\"dds\":{\"writer_max_instances\":110000,\"receive_coalesce_us\":${coalesce:-0}$([[ $fleet == 1 ]] && echo ',"batch":true')},\"sessions\":{\"inactivity_timeout_s\":0,\"workers\":$workers}$([[ ${guard:-1} == 0 ]] && echo ',"tracker":{"guard":false}')}" > "$cfg"
  if [[ $(basename "$srv") == terraloc_bench_dds_echo ]]; then
    [[ $fleet == 1 ]] && { echo "case $name: the bare echo has no fleet batches" >&2; exit 2; }
    "$srv" --dds "$vendor" --domain "$d" --writer-max-instances 110000 --seconds 200 > "$OUT/server-$name.log" 2>&1 &
  else
    "$srv" --dds "$vendor" --domain "$d" --config "$cfg" --log-level warn > "$OUT/server-$name.log" 2>&1 &
  fi
  PID=$!
  sleep 1
  echo "== $name ($(uptime | sed 's/.*load/load/'))" >&2
  # A frozen copy of a build may keep its client library in lib/ beside it.
  libdir=$(dirname "$load")/lib
  timeout 150 env ${LD_LIBRARY_PATH:+LD_LIBRARY_PATH=$LD_LIBRARY_PATH} $([[ -d $libdir ]] && echo "LD_LIBRARY_PATH=$libdir") "$load" load --dds "$vendor" --domain "$d" --levels "$LEVELS" --seconds-per-level "$SECONDS_PER_LEVEL" \
    --server-pid "$PID" --writer-max-instances 110000 "${fleet_args[@]}" ${LOAD_ARGS:-} --json > "$OUT/load-$name.json" || echo "load $name failed: $?" >&2
  stop_pid "$PID" 30
  PID=
  d=$((d + 1))
done
if [[ ${DDSPERF:-1} == 1 ]]; then
  export CYCLONEDDS_URI=file://$CYCLONE_XML
  echo "== ddsperf one way" >&2
  ddsperf_one_way "$d" "$OUT"
fi
python3 - "$OUT" "$@" <<'PY'
import json, re, statistics, sys
out, cases = sys.argv[1], [c.split(":")[0] for c in sys.argv[2:]]
ref = None
try:
    sub = open(f"{out}/ddsperf-sub.txt").read()
    rates = [float(r) for r in re.findall(r"size 64 total \d+ lost \d+ delta \d+ lost \d+ rate ([0-9.]+) kS/s", sub)]
    rates = rates[1:-1] or rates
    ref = statistics.median(rates) * 1000 if rates else None
except OSError:
    pass
md = [f"ddsperf one way: {ref/1e3:.0f} k samples/s" if ref else "ddsperf: not run", "",
      "| case | vehicles | sent /s | answered /s | lost | p50 ms | p99 ms | server CPU % | server RSS MB | client CPU % | answered / ddsperf |",
      "|---|---|---|---|---|---|---|---|---|---|---|"]
for c in cases:
    try:
        levels = json.load(open(f"{out}/load-{c}.json"))["levels"]
    except Exception as e:
        md.append(f"| {c} | failed: {e} |"); continue
    for L in levels:
        lat = L["latency_ms"]
        r = f"{L['achieved_samples_per_s']/ref:.3f}" if ref else ""
        md.append(f"| {c} | {L['vehicles']} | {L['sent_samples_per_s']:,.0f} | {L['achieved_samples_per_s']:,.0f} | {L['lost']} | "
                  f"{lat['p50']:.2f} | {lat['p99']:.1f} | {L['server_cpu_pct']:.0f} | {L['server_rss_mb']:.0f} | "
                  f"{L['client_cpu_pct']:.0f} | {r} |" + (f" saturated: {L['why_saturated']}" if L["saturated"] else "")
                  + (" DUPLICATE ANSWERS: another server on this domain?" if L["answered"] > L["sent"] else ""))
open(f"{out}/capacity_ab.md", "w").write("\n".join(md) + "\n")
print("\n".join(md))
PY

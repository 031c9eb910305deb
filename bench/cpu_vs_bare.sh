#!/usr/bin/env bash
# Per-sample server CPU vs the bare DDS cost, in one run: for each vendor the
# same `terraloc load` levels against terraloc_bench_dds_echo (same transport
# and QoS, answers on the receive thread, no session/tracker) and then against
# terraloc-server; CPU from /proc/<pid>/stat (utime+stime) over each level.
# Bounded: each load run has a timeout (whole script < 4 min with the defaults).
#
#   bench/cpu_vs_bare.sh [BUILD_DIR] [OUT_DIR]
#   VENDORS="cyclone fastdds" LEVELS=100,200 SECONDS_PER_LEVEL=5 DOMAIN_BASE=71
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
source "$ROOT/bench/lib.sh"
BUILD=${1:-$ROOT/build}
OUT=${2:-$ROOT/out/cpu-vs-bare}
VENDORS=${VENDORS:-cyclone fastdds}
LEVELS=${LEVELS:-100,200}
SECONDS_PER_LEVEL=${SECONDS_PER_LEVEL:-5}
DOMAIN_BASE=${DOMAIN_BASE:-71}
mkdir -p "$OUT"
export CYCLONEDDS_URI=file://$ROOT/deploy/dds/cyclone-loopback.xml
export FASTRTPS_DEFAULT_PROFILES_FILE=$ROOT/deploy/dds/fastdds-loopback.xml
CFG=$OUT/server-config.json
echo '{ "status_interval_s": 0, "http": { "enabled": false }, "sessions": { "inactivity_timeout_s": 0 } }' > "$CFG"
PID=
cleanup() { if [[ -n $PID ]] && kill -0 "$PID" 2>/dev/null; then kill -KILL "$PID"; fi; }
trap cleanup EXIT
d=$DOMAIN_BASE
for v in $VENDORS; do
  for what in echo server; do
    if [[ $what == echo ]]; then
      "$BUILD/bin/terraloc_bench_dds_echo" --dds "$v" --domain "$d" --seconds 120 > "$OUT/$what-$v.log" 2>&1 &
    else
      "$BUILD/bin/terraloc-server" --dds "$v" --domain "$d" --config "$CFG" --log-level warn > "$OUT/$what-$v.log" 2>&1 &
    fi
    PID=$!
    sleep 1
    echo "== $v $what: levels $LEVELS" >&2
    timeout 100 "$BUILD/bin/terraloc" load --dds "$v" --domain "$d" --levels "$LEVELS" \
      --seconds-per-level "$SECONDS_PER_LEVEL" --server-pid "$PID" --json > "$OUT/load-$what-$v.json" ||
      echo "load $v $what failed: $?" >&2
    stop_pid "$PID" 50
    PID=
    d=$((d + 1))
  done
done
python3 - "$OUT" $VENDORS <<'PY'
import json, sys
out, vendors = sys.argv[1], sys.argv[2:]
md = ["| vendor | vehicles | answered /s (echo / server) | CPU % (echo / server) | µs CPU per answered sample (echo / server) | server / echo |",
      "|---|---|---|---|---|---|"]
for v in vendors:
    try:
        e = {L["vehicles"]: L for L in json.load(open(f"{out}/load-echo-{v}.json"))["levels"]}
        s = {L["vehicles"]: L for L in json.load(open(f"{out}/load-server-{v}.json"))["levels"]}
    except Exception as ex:
        md.append(f"| {v} | failed: {ex} |"); continue
    for n in sorted(set(e) & set(s)):
        us = lambda L: L["server_cpu_pct"] / 100.0 / max(L["achieved_samples_per_s"], 1e-9) * 1e6
        md.append(f"| {v} | {n} | {e[n]['achieved_samples_per_s']:.0f} / {s[n]['achieved_samples_per_s']:.0f} | "
                  f"{e[n]['server_cpu_pct']:.0f} / {s[n]['server_cpu_pct']:.0f} | {us(e[n]):.1f} / {us(s[n]):.1f} | "
                  f"{us(s[n]) / us(e[n]):.2f} |")
open(f"{out}/cpu_vs_bare.md", "w").write("\n".join(md) + "\n")
print("\n".join(md))
PY

#!/usr/bin/env bash
# Hot-standby failover figures: repeats the failover check (primary + standby,
# 20 vehicles at 100 Hz, primary killed 3 s into an 8 s stream) RUNS times per
# server/client vendor pairing and mode; writes every run's JSON line and a
# markdown table (per-vehicle largest gap p50/max over all vehicles and runs,
# missing and duplicate answers, CPU of each server before the kill).
# Bounded: each run has a 90 s timeout (default 4 pairings x 2 modes x 3 runs < 6 min).
#
#   bench/failover_table.sh [BUILD_DIR] [OUT_DIR]
#   RUNS=3 MODES="kill term" PAIRS="cyclone:cyclone cyclone:fastdds fastdds:cyclone fastdds:fastdds"
#   SERVER_CONFIG=file.json (extra server --config, e.g. ha.takeover_after_s) DOMAIN=139 PORT=18830
#   BATCH=1 (fleet batches: servers with --batch, the fleet through one batching connection)
#   HOG=1 (two spin loops keep both cores busy during every run)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-$ROOT/build}
OUT=${2:-$ROOT/out/failover}
RUNS=${RUNS:-3}
MODES=${MODES:-kill term}
PAIRS=${PAIRS:-cyclone:cyclone cyclone:fastdds fastdds:cyclone fastdds:fastdds}
DOMAIN=${DOMAIN:-139}
PORT=${PORT:-18830}
mkdir -p "$OUT"
export CYCLONEDDS_URI=file://$ROOT/deploy/dds/cyclone-loopback.xml
export FASTRTPS_DEFAULT_PROFILES_FILE=$ROOT/deploy/dds/fastdds-loopback.xml
EXTRA=()
[[ -n ${SERVER_CONFIG:-} ]] && EXTRA=(--server-config "$SERVER_CONFIG")
BATCH=${BATCH:-0}
[[ $BATCH == 1 ]] && EXTRA+=(--batch)
HOG=${HOG:-0}
hogs=()
stop_hogs() { ((${#hogs[@]})) && kill "${hogs[@]}" 2>/dev/null; hogs=(); }
trap stop_hogs EXIT
if [[ $HOG == 1 ]]; then
  for _ in 1 2; do timeout 7200 sh -c 'while :; do :; done' & hogs+=($!); done
fi
RUNS_FILE=$OUT/failover_runs.jsonl
: >"$RUNS_FILE"
for mode in $MODES; do
  for pair in $PAIRS; do
    srv=${pair%%:*} cli=${pair##*:}
    for run in $(seq 1 "$RUNS"); do
      line=$(timeout 90 "$BUILD/bin/terraloc_failover_check" --server-bin "$BUILD/bin/terraloc-server" \
        --server-dds "$srv" --client-dds "$cli" --mode "$mode" --domain "$DOMAIN" --port "$PORT" \
        --vehicles 20 --rate 100 --seconds 8 --stop-at 3 --gap-bound 1.5 "${EXTRA[@]}" \
        --log-prefix "$OUT/$srv-$cli-$mode-$run" 2>"$OUT/$srv-$cli-$mode-$run.err" | tail -1) || true
      [[ $line == \{* ]] || line="{\"server_dds\":\"$srv\",\"client_dds\":\"$cli\",\"mode\":\"$mode\",\"result\":\"NO OUTPUT\"}"
      line=$(jq -c --argjson b "$BATCH" --argjson h "$HOG" '. + {batch: ($b == 1), hog: ($h == 1)}' <<<"$line")
      echo "$line" >>"$RUNS_FILE"
      echo "$srv servers, $cli clients, $mode, run $run: $line"
    done
  done
done
{
  echo "| servers | clients | stop | batches | runs passed | largest gap per vehicle: p50 of runs' p50 / max [s] | missing | delivered twice | re-sent, dropped by the client | CPU primary / standby [% of a core] |"
  echo "|---|---|---|---|---|---|---|---|---|---|"
  jq -rs 'def avg: if length == 0 then "-" else (add / length | round) end;
    group_by([.mode, .batch, .server_dds, .client_dds])[] |
    "| \(.[0].server_dds) | \(.[0].client_dds) | \(.[0].mode) | \(if .[0].batch then "yes" else "no" end) | \([.[] | select(.result == "PASS")] | length)/\(length) | " +
    "\([.[] | .gap_p50_s // empty] | sort | .[(length / 2 | floor)] // 0 | . * 1000 | round / 1000) / " +
    "\([.[] | .gap_max_s // empty] | max // 0 | . * 1000 | round / 1000) | " +
    "\([.[] | .missing // 0] | add) | \([.[] | .duplicates // 0] | add) | \([.[] | .duplicates_dropped // 0] | add) | " +
    "\([.[] | .cpu_primary_pct // empty] | avg) / \([.[] | .cpu_standby_pct // empty] | avg) |"' \
    "$RUNS_FILE"
} >"$OUT/failover_table.md"
cat "$OUT/failover_table.md"

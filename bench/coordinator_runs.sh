#!/usr/bin/env bash
# Region ownership through etcd under load: RUNS runs per MODE of three
# sharded servers on the builtin map (srv-r0, srv-r1 Cyclone, srv-r2 Fast
# DDS; server r owns region r and backs up region r+1 mod 3 — srv-r0 backs up
# 1, srv-r1 2, srv-r2 0), one throwaway etcd, a 12-vehicle
# `terraloc sim --regions 3` fleet (Cyclone clients, 100 Hz).
#   start  servers started in a random order, 0-1.5 s apart; the fleet starts
#          with the first one (streaming while the others come up)
#   kill   as start, then kill -9 of srv-r1 KILL_AT s into the drive
#   stall  as start, then SIGSTOP of srv-r1 for twice the lease, SIGCONT
# HOG=1 (default) keeps both cores busy (two spin loops) for every run.
# Per run: duplicates and missing answers over all vehicles, missing after
# each vehicle's first answer, the largest gap, and for kill/stall the time
# from the fault to the backup holding the region and to its first resumed
# session. Every process is bounded (etcd, hogs, fleet by timeout; servers
# stopped after the fleet, SIGKILL after 10 s); writes OUT/runs.jsonl and
# OUT/table.md.
#
#   bench/coordinator_runs.sh [BUILD_DIR] [OUT_DIR]
#   RUNS=20 MODES="start kill stall" HOG=1 DURATION=30 KILL_AT=15 DOMAIN=190 PORT=18950
set -uo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-$ROOT/build}
OUT=${2:-$ROOT/out/coordinator}
RUNS=${RUNS:-20}
MODES=${MODES:-start kill stall}
HOG=${HOG:-1}
DURATION=${DURATION:-30}
KILL_AT=${KILL_AT:-15}
DOMAIN=${DOMAIN:-190}
PORT=${PORT:-18950}
SERVER=$BUILD/bin/terraloc-server CLI=$BUILD/bin/terraloc
command -v etcd >/dev/null || { echo "etcd is not installed (scripts/setup installs etcd-server)" >&2; exit 1; }
[[ -x $SERVER && -x $CLI ]] || { echo "build first: $SERVER, $CLI" >&2; exit 1; }
mkdir -p "$OUT"
export CYCLONEDDS_URI=file://$ROOT/deploy/dds/cyclone-loopback.xml
export FASTRTPS_DEFAULT_PROFILES_FILE=$ROOT/deploy/dds/fastdds-loopback.xml
. "$ROOT/bench/lib.sh"
RUNS_FILE=$OUT/runs.jsonl
: >"$RUNS_FILE"
epoch_of_log_line() {  # "[2026-12-25 03:35:33.466] ..." -> seconds since the epoch
  date -d "$(sed -n 's/^\[\([0-9-]* [0-9:.]*\)\].*/\1/p' <<<"$1")" +%s.%N
}
one_run() {  # MODE RUN -> one JSON line on stdout
  local mode=$1 run=$2 dir=$OUT/$1-$2 pids=() hogs=() etcd order t_fault=""
  rm -rf "$dir" && mkdir -p "$dir"
  timeout $((DURATION + 60)) etcd --name b --data-dir "$dir/etcd" --listen-client-urls "http://127.0.0.1:$((PORT + 10))" \
    --advertise-client-urls "http://127.0.0.1:$((PORT + 10))" --listen-peer-urls "http://127.0.0.1:$((PORT + 11))" \
    --initial-advertise-peer-urls "http://127.0.0.1:$((PORT + 11))" --initial-cluster "b=http://127.0.0.1:$((PORT + 11))" \
    >"$dir/etcd.log" 2>&1 &
  etcd=$!
  for _ in $(seq 1 100); do curl -sf -m 1 "http://127.0.0.1:$((PORT + 10))/health" | grep -q true && break; sleep 0.1; done
  if [[ $HOG == 1 ]]; then
    for _ in 1 2; do timeout $((DURATION + 60)) sh -c 'while :; do :; done' & hogs+=($!); done
  fi
  order=$(shuf -e 0 1 2 | tr '\n' ' ')
  local vendor=(cyclone cyclone fastdds) first=1 sim
  declare -A pid_of
  for r in $order; do
    "$SERVER" --dds "${vendor[$r]}" --domain "$DOMAIN" --http-port $((PORT + r)) \
      --server-id "srv-r$r" --regions 3 --own "$r" --backup $(((r + 1) % 3)) \
      --coordinator "http://127.0.0.1:$((PORT + 10))" --inactivity-timeout 60 >"$dir/srv-r$r.log" 2>&1 &
    pid_of[$r]=$!
    pids+=($!)
    if [[ $first == 1 ]]; then
      timeout $((DURATION + 45)) "$CLI" sim --vehicles 12 --duration "$DURATION" --dds cyclone --domain "$DOMAIN" \
        --regions 3 --connect-timeout 30 --json >"$dir/sim.json" 2>"$dir/sim.err" &
      sim=$!
      first=0
    fi
    sleep "$(awk -v r="$RANDOM" 'BEGIN { printf "%.2f", (r % 150) / 100 }')"
  done
  if [[ $mode != start ]]; then
    # The fleet's clock starts when it connects: wait for srv-r1's first answers, then KILL_AT s.
    sleep "$KILL_AT"
    t_fault=$(date +%s.%N)
    echo "$t_fault" >"$dir/fault_time"
    if [[ $mode == kill ]]; then
      kill -9 "${pid_of[1]}"
    else
      kill -STOP "${pid_of[1]}"
      sleep 6
      kill -CONT "${pid_of[1]}"
    fi
  fi
  wait "$sim"
  local sim_rc=$?
  for p in "${pids[@]}"; do kill -CONT "$p" 2>/dev/null; stop_pid "$p" 100; done
  for p in "${hogs[@]}"; do kill "$p" 2>/dev/null; wait "$p" 2>/dev/null; done
  kill "$etcd" 2>/dev/null; wait "$etcd" 2>/dev/null
  local takeover=null resume=null line
  if [[ -n $t_fault ]]; then
    # srv-r0 backs up region 1.
    line=$(grep -m1 "coordinator: region 1 was left by its holder" "$dir/srv-r0.log" || true)
    [[ -n $line ]] && takeover=$(awk -v a="$(epoch_of_log_line "$line")" -v b="$t_fault" 'BEGIN { printf "%.3f", a - b }')
    line=$(grep -m1 "resuming from srv-r1's last status" "$dir/srv-r0.log" || true)
    [[ -n $line ]] && resume=$(awk -v a="$(epoch_of_log_line "$line")" -v b="$t_fault" 'BEGIN { printf "%.3f", a - b }')
  fi
  if [[ $sim_rc != 0 ]] || ! jq -e '.vehicles | length == 12' "$dir/sim.json" >/dev/null 2>&1; then
    echo "{\"mode\":\"$mode\",\"run\":$run,\"order\":\"$order\",\"result\":\"SIM FAILED (rc $sim_rc): $(tail -1 "$dir/sim.err" | tr -d '"\\')\"}"
    return
  fi
  jq -c --arg mode "$mode" --argjson run "$run" --arg order "$order" --argjson takeover "$takeover" \
    --argjson resume "$resume" '{mode: $mode, run: $run, order: $order,
      published: ([.vehicles[].published] | add), duplicates: ([.vehicles[].duplicates] | add),
      missing: ([.vehicles[].missing] | add), missing_after_first: ([.vehicles[].missing_after_first_answer] | add),
      vehicles_missing: ([.vehicles[] | select(.missing_after_first_answer > 0)] | length),
      max_gap_s: ([.vehicles[].max_gap_s] | max), takeover_s: $takeover, first_resume_s: $resume}
      | .result = (if .duplicates > 0 then "DUPLICATES" elif $mode == "start" and .missing_after_first > 0
                   then "MISSING" else "PASS" end)' "$dir/sim.json"
}
for mode in $MODES; do
  for run in $(seq 1 "$RUNS"); do
    line=$(one_run "$mode" "$run")
    echo "$line" >>"$RUNS_FILE"
    echo "$mode run $run/$RUNS: $line" >&2
  done
done
{
  echo "| fault | runs passed | duplicates (all runs) | missing after the first answer: runs with any / total | largest gap p50 / max [s] | fault → backup holds the region p50 / max [s] | fault → first resumed session p50 / max [s] |"
  echo "|---|---|---|---|---|---|---|"
  jq -rs 'def q(f): [.[] | f // empty] | sort | if length == 0 then "-" else "\(.[(length / 2 | floor)]) / \(max)" end;
    group_by(.mode)[] |
    "| \(.[0].mode) | \([.[] | select(.result == "PASS")] | length)/\(length) | \([.[] | .duplicates // 0] | add) | " +
    "\([.[] | select((.missing_after_first // 0) > 0)] | length) / \([.[] | .missing_after_first // 0] | add) | " +
    "\(q(.max_gap_s | . * 100 | round / 100)) | \(q(.takeover_s)) | \(q(.first_resume_s)) |"' "$RUNS_FILE"
} >"$OUT/table.md"
cat "$OUT/table.md"

#!/usr/bin/env bash
# Fleet shape: the same vehicles at the same rate spread over P participants
# (`terraloc load --participants P`, one process each; P=1: one participant
# for all, as a gateway), per DDS vendor, with answer routing on and off (the
# server's dds.route_answers). Per run: server CPU per answered sample, lost
# answers, latency, estimate samples each vehicle's participant received per
# second (all / for other participants' vehicles), the load generators' own
# CPU. Compare as ratios within one run of this script. The load generators
# run at nice NICE (10): 200 participant processes on 2 cores otherwise take
# the server's CPU time (CFS shares it per thread), which measures the host,
# not the server.
# Bounded: each ramp has a 300 s timeout; default 2 vendors x 4 P x 2 modes.
#
#   bench/participants_table.sh [BUILD_DIR] [OUT_DIR]
#   PS="1 20 100 200" VEHICLES=200 RATE=100 SECONDS=10 STAGGER=4 VENDORS="cyclone fastdds" ROUTES="true false"
#   DOMAIN=150 PORT=18990 NICE=10 PIN=0
# VEHICLES=P: one vehicle per participant (P vehicles at each P): capacity in a fleet's shape.
# PIN=1: the server on CPU 0, the load generators on the other CPUs
# (taskset), so the server's core is not shared with P generator processes.
# COALESCE_US: the server's dds.receive_coalesce_us (0).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
source "$ROOT/bench/lib.sh"
BUILD=${1:-$ROOT/build}
OUT=${2:-$ROOT/out/participants}
PS=${PS:-1 20 100 200}
VEHICLES=${VEHICLES:-200}
RATE=${RATE:-100}
SECONDS_PER_LEVEL=${SECONDS:-10}
STAGGER=${STAGGER:-4}
VENDORS=${VENDORS:-cyclone fastdds}
ROUTES=${ROUTES:-true false}
DOMAIN=${DOMAIN:-150}
PORT=${PORT:-18990}
NICE=${NICE:-10}
PIN=${PIN:-0}
COALESCE_US=${COALESCE_US:-0}
SRV_CPUS=() GEN_CPUS=()
if [[ $PIN == 1 ]]; then
  SRV_CPUS=(taskset -c 0)
  GEN_CPUS=(taskset -c "1-$(($(nproc) - 1))")
fi
mkdir -p "$OUT"
# Servers: the loopback files. Cyclone vehicles: cyclone-loopback-vehicle.xml
# (no participant index, discovery of the servers only; the loopback file
# allows 101 participants per domain). Fast DDS vehicles:
# fastdds-loopback-vehicle.xml (announcements to participant id 0 only: the
# server, started first; participant ids past 100; ids past 119 use the
# ports of domain DOMAIN+1).
# SERVER_CYCLONE_EXTRA: Cyclone XML appended to the server's configuration,
# e.g. '<Internal><HeartbeatInterval>1s</HeartbeatInterval></Internal>'.
SERVER_CYCLONE=file://$ROOT/deploy/dds/cyclone-loopback.xml${SERVER_CYCLONE_EXTRA:+,$SERVER_CYCLONE_EXTRA}
VEHICLE_CYCLONE=${VEHICLE_CYCLONE:-file://$ROOT/deploy/dds/cyclone-loopback-vehicle.xml}
SERVER_FASTDDS=$ROOT/deploy/dds/fastdds-loopback.xml
VEHICLE_FASTDDS=${VEHICLE_FASTDDS:-$ROOT/deploy/dds/fastdds-loopback-vehicle.xml}
SRV_PID=
cleanup() { [[ -n $SRV_PID ]] && stop_pid "$SRV_PID"; SRV_PID=; }
trap cleanup EXIT
RUNS=$OUT/participants_runs.jsonl
: >"$RUNS"
for vendor in $VENDORS; do
  for route in $ROUTES; do
    for p in $PS; do
      tag=$vendor-route_$route-p$p
      vehicles=$VEHICLES
      [[ $VEHICLES == P ]] && vehicles=$p
      printf '{"status_interval_s":0,"sessions":{"inactivity_timeout_s":0},"dds":{"route_answers":%s,"writer_max_instances":5000,"receive_coalesce_us":%s}}\n' \
        "$route" "$COALESCE_US" >"$OUT/$tag.config.json"
      CYCLONEDDS_URI=$SERVER_CYCLONE FASTRTPS_DEFAULT_PROFILES_FILE=$SERVER_FASTDDS "${SRV_CPUS[@]}" "$BUILD/bin/terraloc-server" --dds "$vendor" --domain "$DOMAIN" --http-port "$PORT" \
        --config "$OUT/$tag.config.json" --log-level warn >"$OUT/$tag.server.log" 2>&1 &
      SRV_PID=$!
      sleep 1
      extra=()
      ((p > 1)) && extra=(--participants "$p")
      if CYCLONEDDS_URI=$VEHICLE_CYCLONE FASTRTPS_DEFAULT_PROFILES_FILE=$VEHICLE_FASTDDS timeout 300 "${GEN_CPUS[@]}" nice -n "$NICE" "$BUILD/bin/terraloc" load --dds "$vendor" --domain "$DOMAIN" --levels "$vehicles" \
        --rate "$RATE" --seconds-per-level "$SECONDS_PER_LEVEL" --stagger "$STAGGER" --server-pid "$SRV_PID" \
        --connect-timeout 120 --max-p99-ms 100000 --max-loss 1 "${extra[@]}" --json \
        >"$OUT/$tag.load.json" 2>"$OUT/$tag.load.err"; then
        metrics=$(curl -sf -m 5 "http://127.0.0.1:$PORT/metrics" || true)
        matched=$(awk '$1 == "terraloc_answer_routes_matched" {print $2}' <<<"$metrics")
        jq -c --arg v "$vendor" --argjson r "$route" --argjson p "$p" --arg m "${matched:-}" \
          '.levels[-1] + {discovery: .discovery, vendor: $v, route_answers: $r, participants_asked: $p,
                          routes_matched: (if $m == "" then null else ($m | tonumber) end)}' \
          "$OUT/$tag.load.json" >>"$RUNS"
      else
        echo "{\"vendor\":\"$vendor\",\"route_answers\":$route,\"participants_asked\":$p,\"result\":\"FAILED\"}" >>"$RUNS"
      fi
      tail -n 1 "$RUNS"
      cleanup
      sleep 1
    done
  done
done
{
  echo "| vendor | routing | participants | answered / sent | lost | p50 / p99 [ms] | server CPU per answer [µs] | ratio to P=1 | estimates received per vehicle [1/s] | of them for others | load generators' CPU [% of a core] | all participants matched [s] / loopback bytes meanwhile [MB] |"
  echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
  jq -rs 'group_by([.vendor, .route_answers])[] |
    (map(select(.participants_asked == 1))[0].server_cpu_us_per_answer // null) as $base |
    .[] | if .result == "FAILED" then
      "| \(.vendor) | \(.route_answers) | \(.participants_asked) | failed | | | | | | | | |"
    else
      "| \(.vendor) | \(if .route_answers then "on" else "off" end) | \(.participants) | \(.answered) / \(.sent) | \(.lost) | " +
      "\(.latency_ms.p50 * 100 | round / 100) / \(.latency_ms.p99 * 100 | round / 100) | " +
      "\(.server_cpu_us_per_answer * 10 | round / 10) | " +
      "\(if $base then (.server_cpu_us_per_answer / $base * 100 | round / 100) else "-" end) | " +
      "\(.estimates_received_per_vehicle_per_s * 10 | round / 10) | " +
      "\(.estimates_for_other_vehicles_per_vehicle_per_s * 10 | round / 10) | \(.client_cpu_pct | round) | " +
      "\(if .discovery then "\(.discovery.all_connected_s * 100 | round / 100) / \((.discovery.loopback_bytes // 0) / 1e4 | round / 100)" else "-" end) |"
    end' "$RUNS"
} >"$OUT/participants_table.md"
cat "$OUT/participants_table.md"

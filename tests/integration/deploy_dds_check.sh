#!/bin/sh
# The DDS configuration files of deploy/dds/, loaded by the real libraries: a
# server and a 3-vehicle simulated fleet on loopback must exchange every
# sample and estimate with each file.
#   cyclone-unicast   Cyclone server + Cyclone fleet, cyclone-unicast.xml (peers, no multicast)
#   fastdds-unicast   Fast DDS server + Fast DDS fleet, fastdds-unicast.xml
#   mixed-unicast     Cyclone server (cyclone-unicast.xml) + Fast DDS fleet (fastdds-unicast.xml), and the reverse
#   loopback-vehicle  Cyclone fleet with cyclone-loopback-vehicle.xml and Fast DDS
#                     fleet with fastdds-loopback-vehicle.xml (servers-only discovery)
#                     against a Cyclone server (cyclone-loopback.xml) and a Fast DDS
#                     server (fastdds-loopback.xml)
#   discovery-server  Fast DDS server + fleet as clients of fast-discovery-server
#                     (fastdds-discovery-client.xml); first without the discovery
#                     server running, where the fleet must fail to find the server.
# Usage: deploy_dds_check.sh MODE SOURCE_DIR SERVER_BIN CLI_BIN DOMAIN PORT OUTDIR
set -u
MODE=$1 SRC=$2 SERVER=$3 CLI=$4 DOMAIN=$5 PORT=$6 OUT=$7
DDS_DIR=$SRC/deploy/dds
mkdir -p "$OUT"
SP= DSP=
cleanup() { [ -n "$SP" ] && kill -INT "$SP" 2>/dev/null; [ -n "$DSP" ] && kill "$DSP" 2>/dev/null; }
fail() { echo "FAIL: $*"; cleanup; exit 1; }
# Cyclone's unicast file reads its interface and peers from the environment:
# pin it to loopback here.
export TERRALOC_DDS_AUTODETERMINE=false TERRALOC_DDS_INTERFACE=lo
unset CYCLONEDDS_URI FASTRTPS_DEFAULT_PROFILES_FILE

env_for() {  # vendor -> the environment assignment for its file in this mode
  case "$MODE:${2:-server}:$1" in
    loopback-vehicle:server:cyclone) echo "CYCLONEDDS_URI=file://$DDS_DIR/cyclone-loopback.xml" ;;
    loopback-vehicle:server:fastdds) echo "FASTRTPS_DEFAULT_PROFILES_FILE=$DDS_DIR/fastdds-loopback.xml" ;;
    loopback-vehicle:fleet:cyclone) echo "CYCLONEDDS_URI=file://$DDS_DIR/cyclone-loopback-vehicle.xml" ;;
    loopback-vehicle:fleet:fastdds) echo "FASTRTPS_DEFAULT_PROFILES_FILE=$DDS_DIR/fastdds-loopback-vehicle.xml" ;;
    discovery-server:*:fastdds) echo "FASTRTPS_DEFAULT_PROFILES_FILE=$DDS_DIR/fastdds-discovery-client.xml" ;;
    *:*:cyclone) echo "CYCLONEDDS_URI=file://$DDS_DIR/cyclone-unicast.xml" ;;
    *:*:fastdds) echo "FASTRTPS_DEFAULT_PROFILES_FILE=$DDS_DIR/fastdds-unicast.xml" ;;
  esac
}

start_server() {  # vendor
  env "$(env_for "$1")" "$SERVER" --dds "$1" --domain "$DOMAIN" --http-port "$PORT" \
      --inactivity-timeout 60 >"$OUT/server-$1.log" 2>&1 &
  SP=$!
  for i in $(seq 1 100); do curl -sf "http://127.0.0.1:$PORT/readyz" >/dev/null && return 0; sleep 0.1; done
  fail "server ($1) not ready"
}
stop_server() { kill -INT "$SP"; wait "$SP" || fail "server exit status"; SP=; }

run_fleet() {  # server-vendor client-vendor
  env "$(env_for "$2" fleet)" "$CLI" sim --dds "$2" --domain "$DOMAIN" --vehicles 3 --duration 4 \
      --connect-timeout 20 --json >"$OUT/sim-$1-$2.json" 2>"$OUT/sim-$1-$2.err" || { cat "$OUT/sim-$1-$2.err"; fail "fleet ($2 -> $1 server)"; }
  jq -e '.vehicles | length == 3 and all(.published == 400 and .answered == 400 and .mean_abs_error_m < 5)' \
     "$OUT/sim-$1-$2.json" >/dev/null || { cat "$OUT/sim-$1-$2.json"; fail "not every sample answered ($2 fleet, $1 server)"; }
  echo "ok: $1 server, $2 fleet: 3 x 400 samples answered"
}

case $MODE in
  cyclone-unicast) start_server cyclone; run_fleet cyclone cyclone; stop_server ;;
  fastdds-unicast) start_server fastdds; run_fleet fastdds fastdds; stop_server ;;
  mixed-unicast)
    start_server cyclone; run_fleet cyclone fastdds; stop_server
    start_server fastdds; run_fleet fastdds cyclone; stop_server ;;
  loopback-vehicle)
    start_server cyclone; run_fleet cyclone cyclone; run_fleet cyclone fastdds; stop_server
    start_server fastdds; run_fleet fastdds cyclone; run_fleet fastdds fastdds; stop_server ;;
  discovery-server)
    command -v fast-discovery-server >/dev/null || fail "fast-discovery-server not installed (fastdds-tools)"
    start_server fastdds
    # Control: without the discovery server nobody discovers anybody.
    if env "$(env_for fastdds fleet)" "$CLI" sim --dds fastdds --domain "$DOMAIN" --vehicles 1 --duration 1 \
         --connect-timeout 4 --json >"$OUT/sim-no-ds.json" 2>"$OUT/sim-no-ds.err"; then
      fail "the fleet found the server without a discovery server: the client profile is not in effect"
    fi
    echo "ok: no discovery server, no match ($(tail -1 "$OUT/sim-no-ds.err"))"
    fast-discovery-server -i 0 -l 127.0.0.1 -p 11811 >"$OUT/discovery-server.log" 2>&1 &
    DSP=$!
    run_fleet fastdds fastdds
    stop_server
    kill "$DSP"; DSP= ;;
  *) fail "unknown mode $MODE" ;;
esac
echo "ok: $MODE"

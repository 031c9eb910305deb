#!/usr/bin/env bash
# Throughput cost of DDS Security: for each vendor, the same `terraloc load`
# ramp against terraloc-server unsecured and secured (PKI-DH, signed
# governance/permissions, AES-GCM ENCRYPT on everything), back to back, plus
# ddsperf (Cyclone) with and without the same security. Bounded: every step
# has a timeout (whole script < 6 min). Writes JSON + a markdown table.
# Domains DOMAIN_BASE .. DOMAIN_BASE+3.
#
#   bench/security_cost.sh [BUILD_DIR] [OUT_DIR]
#   LEVELS=50,100,200,400 SECONDS_PER_LEVEL=4 VENDORS="cyclone fastdds" DOMAIN_BASE=146
#   PARTS="ramp cpu ddsperf"  (cpu: CPU time per answered sample, fixed 20-vehicle x 10 s sim, twice per mode)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-$ROOT/build}
OUT=${2:-$ROOT/out/security-cost}
LEVELS=${LEVELS:-50,100,200,400}
SECONDS_PER_LEVEL=${SECONDS_PER_LEVEL:-4}
VENDORS=${VENDORS:-cyclone fastdds}
DOMAIN_BASE=${DOMAIN_BASE:-146}
mkdir -p "$OUT"
export CYCLONEDDS_URI=file://$ROOT/deploy/dds/cyclone-loopback.xml
export FASTRTPS_DEFAULT_PROFILES_FILE=$ROOT/deploy/dds/fastdds-loopback.xml
PKI=$OUT/pki
"$ROOT/scripts/security-init" --out "$PKI" >/dev/null
SRV_PID=
cleanup() { if [[ -n $SRV_PID ]] && kill -0 "$SRV_PID" 2>/dev/null; then kill -INT "$SRV_PID"; sleep 2; kill -KILL "$SRV_PID" 2>/dev/null || true; fi; }
trap cleanup EXIT
CFG=$OUT/server-config.json
echo '{"status_interval_s":0,"http":{"enabled":false},"dds":{"writer_max_instances":5000},"sessions":{"inactivity_timeout_s":0}}' >"$CFG"

PARTS=${PARTS:-ramp cpu ddsperf}
has() { [[ " $PARTS " == *" $1 "* ]]; }
d=$DOMAIN_BASE
for v in $VENDORS; do
  has ramp || continue
  for mode in unsecured secured; do
    srv_sec=(); cli_sec=()
    if [[ $mode == secured ]]; then
      srv_sec=(--security-dir "$PKI" --identity server); cli_sec=(--security-dir "$PKI" --identity vehicle)
    fi
    echo "== $v $mode: levels $LEVELS, ${SECONDS_PER_LEVEL} s each" >&2
    "$BUILD/bin/terraloc-server" --dds "$v" --domain "$d" --config "$CFG" --log-level warn \
      "${srv_sec[@]}" >"$OUT/server-$v-$mode.log" 2>&1 &
    SRV_PID=$!
    sleep 1
    timeout 120 "$BUILD/bin/terraloc" load --dds "$v" --domain "$d" --levels "$LEVELS" \
      --seconds-per-level "$SECONDS_PER_LEVEL" --server-pid "$SRV_PID" --writer-max-instances 5000 \
      "${cli_sec[@]}" --json >"$OUT/load-$v-$mode.json" || echo "load $v $mode failed: $?" >&2
    kill -INT "$SRV_PID"; wait "$SRV_PID" 2>/dev/null || true; SRV_PID=
  done
  d=$((d + 1))
done

# CPU time per answered sample: a fixed workload (20 vehicles x 10 s x 100 Hz =
# 20,000 samples), unsecured and secured alternating, twice each. CPU time is
# what the processes consumed, so it is less sensitive to a busy machine than
# the achieved rate.
clk=$(getconf CLK_TCK)
cpu_s() { awk -v t="$clk" '{print ($14 + $15) / t}' "/proc/$1/stat"; }
d=$((DOMAIN_BASE + 2))
: >"$OUT/cpu.txt"
for v in $VENDORS; do
  has cpu || continue
  for rep in 1 2; do for mode in unsecured secured; do
    srv_sec=(); cli_sec=()
    if [[ $mode == secured ]]; then
      srv_sec=(--security-dir "$PKI" --identity server); cli_sec=(--security-dir "$PKI" --identity vehicle)
    fi
    "$BUILD/bin/terraloc-server" --dds "$v" --domain "$d" --config "$CFG" --log-level warn "${srv_sec[@]}" \
      >"$OUT/server-cpu-$v-$mode-$rep.log" 2>&1 &
    SRV_PID=$!
    sleep 1
    TIMEFORMAT='%U %S'
    { time timeout 60 "$BUILD/bin/terraloc" sim --vehicles 20 --duration 10 --dds "$v" --domain "$d" "${cli_sec[@]}" \
        --json >"$OUT/sim-cpu-$v-$mode-$rep.json" 2>/dev/null; } 2>"$OUT/time-cpu-$v-$mode-$rep.txt" || true
    srv=$(cpu_s "$SRV_PID")
    kill -INT "$SRV_PID"; wait "$SRV_PID" 2>/dev/null || true; SRV_PID=
    answered=$(jq '[.vehicles[].answered] | add' "$OUT/sim-cpu-$v-$mode-$rep.json" 2>/dev/null || echo 0)
    cli=$(awk '{print $1 + $2}' "$OUT/time-cpu-$v-$mode-$rep.txt")
    echo "$v $mode $rep $answered $srv $cli" | tee -a "$OUT/cpu.txt" >&2
  done; done
  d=$((d + 1))
done

# ddsperf: 64-byte reliable samples one way, with and without the vehicle identity's security.
ddsperf_rate() {  # outfile [security dir]
  local q=""
  if [[ $# -gt 1 ]]; then
    local s=$2
    q="<Security><Authentication><Library path=\"dds_security_auth\" initFunction=\"init_authentication\" finalizeFunction=\"finalize_authentication\"/><IdentityCA>file:$s/identity_ca.pem</IdentityCA><IdentityCertificate>file:$s/vehicle/identity.pem</IdentityCertificate><PrivateKey>file:$s/vehicle/identity_key.pem</PrivateKey></Authentication><AccessControl><Library path=\"dds_security_ac\" initFunction=\"init_access_control\" finalizeFunction=\"finalize_access_control\"/><PermissionsCA>file:$s/permissions_ca.pem</PermissionsCA><Governance>file:$s/ddsperf-governance.p7s</Governance><Permissions>file:$s/ddsperf/permissions.p7s</Permissions></AccessControl><Cryptographic><Library path=\"dds_security_crypto\" initFunction=\"init_crypto\" finalizeFunction=\"finalize_crypto\"/></Cryptographic></Security>"
  fi
  CYCLONEDDS_URI="$CYCLONEDDS_URI,<Domain id=\"any\">$q</Domain>" timeout 15 ddsperf -i "$d" -D 10 sub >"$1-sub.txt" 2>&1 &
  local sub=$!
  sleep 1
  CYCLONEDDS_URI="$CYCLONEDDS_URI,<Domain id=\"any\">$q</Domain>" timeout 15 ddsperf -i "$d" -D 8 pub size 64 >"$1-pub.txt" 2>&1 || true
  wait $sub || true
}
# ddsperf's own topics (DDSPerf*) need a governance and grant of their own: same
# protection, topic expression "*", any partition (signed with the same permissions CA).
sed -e 's/@PROTECTION@/ENCRYPT/g' -e 's|<topic_expression>terraloc_\*</topic_expression>|<topic_expression>*</topic_expression>|' \
  "$ROOT/deploy/security/governance.xml" >"$PKI/ca/ddsperf-governance.xml"
openssl smime -sign -text -in "$PKI/ca/ddsperf-governance.xml" -out "$PKI/ddsperf-governance.p7s" \
  -signer "$PKI/permissions_ca.pem" -inkey "$PKI/ca/permissions_ca_key.pem"
mkdir -p "$PKI/ddsperf"
sed -e 's|<topic>terraloc_attitude</topic><topic>terraloc_session</topic></topics>|<topic>*</topic></topics><partitions><partition>*</partition></partitions>|' \
    -e 's|<topic>terraloc_estimate</topic></topics>|<topic>*</topic></topics><partitions><partition>*</partition></partitions>|' \
    "$PKI/vehicle/permissions.xml" >"$PKI/ca/ddsperf-permissions.xml"
openssl smime -sign -text -in "$PKI/ca/ddsperf-permissions.xml" -out "$PKI/ddsperf/permissions.p7s" \
  -signer "$PKI/permissions_ca.pem" -inkey "$PKI/ca/permissions_ca_key.pem"
d=$DOMAIN_BASE  # the ramp's domains again (nothing else runs on them by now)
if has ddsperf; then
  ddsperf_rate "$OUT/ddsperf-unsecured"
  d=$((d + 1))
  ddsperf_rate "$OUT/ddsperf-secured" "$PKI"
fi

rate() { grep -o 'size 64 total [0-9]* lost [0-9]* delta [0-9]* lost [0-9]* rate [0-9.]* kS/s' "$1" \
         | awk '{print $NF=="kS/s" ? $(NF-1) : $NF}' | sed '1d;$d' | sort -n | awk '{a[NR]=$1} END {print (NR ? a[int((NR+1)/2)] : "n/a")}'; }
{
  if has ramp; then
  echo "| vendor | mode | vehicles | offered /s | achieved /s | lost | p50 ms | p99 ms | server CPU % | client CPU % |"
  echo "|---|---|---|---|---|---|---|---|---|---|"
  for v in $VENDORS; do for mode in unsecured secured; do
    jq -r --arg v "$v" --arg m "$mode" '.levels[] | "| \($v) | \($m) | \(.vehicles) | \(.offered_samples_per_s|round) | \(.achieved_samples_per_s|round) | \(.lost) | \(.latency_ms.p50*100|round/100) | \(.latency_ms.p99*100|round/100) | \(.server_cpu_pct|round) | \(.client_cpu_pct|round) |" + (if .saturated then " saturated: \(.why_saturated)" else "" end)' \
      "$OUT/load-$v-$mode.json" 2>/dev/null || echo "| $v | $mode | run failed | | | | | | | |"
  done; done
  fi
  echo
  echo "| vendor | mode | run | answered | server CPU s | server µs/sample | client CPU s | client µs/sample |"
  echo "|---|---|---|---|---|---|---|---|"
  awk '$4 > 0 {printf "| %s | %s | %s | %d | %.2f | %.0f | %.2f | %.0f |\n", $1, $2, $3, $4, $5, 1e6 * $5 / $4, $6, 1e6 * $6 / $4}' "$OUT/cpu.txt"
  echo
  echo "ddsperf (Cyclone, 64 B reliable, one way, median of the per-second rates): unsecured $(rate "$OUT/ddsperf-unsecured-sub.txt") kS/s, secured (ENCRYPT) $(rate "$OUT/ddsperf-secured-sub.txt") kS/s"
} | tee "$OUT/security_cost.md"

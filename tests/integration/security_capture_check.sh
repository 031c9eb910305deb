#!/bin/sh
# Encryption on the wire: captures the domain's loopback RTPS traffic while a
# 2-vehicle fleet runs against terraloc-server, three times:
#   unsecured                      -> the vehicle ids are in the capture (control),
#                                     and an unsecured client receives estimates (control
#                                     for the intruder of security_check.sh);
#   secured, protection NONE       -> still in the capture (authentication alone hides nothing);
#   secured, protection ENCRYPT    -> traffic captured, no vehicle id in it.
# Exit 77 (skip) only if the capture socket needs privileges we lack.
# Usage: security_capture_check.sh SERVER_BIN TERRALOC_BIN CAPTURE_BIN INTRUDER_BIN SECURITY_INIT DDS DOMAIN PORT OUTDIR
set -u
SERVER=$1 CLI=$2 CAPTURE=$3 INTRUDER=$4 INIT=$5 DDS=$6 DOMAIN=$7 PORT=$8 OUT=$9
rm -rf "$OUT"; mkdir -p "$OUT"
ID="cap$DOMAIN-$$-"  # vehicle id prefix: unique to this run (other runs on the machine may use sim's default)
URL=http://127.0.0.1:$PORT
SP=
fail() { echo "FAIL: $*"; [ -n "$SP" ] && kill -INT "$SP" 2>/dev/null; exit 1; }
"$INIT" --out "$OUT/pki" >"$OUT/init.log" 2>&1 || fail "security-init"
"$INIT" --out "$OUT/pki-none" --protection none >>"$OUT/init.log" 2>&1 || fail "security-init --protection none"

run() {  # mode [security dir]
  mode=$1 dir=${2:-}
  sec=""; [ -n "$dir" ] && sec="--security-dir $dir"
  "$SERVER" --dds "$DDS" --domain "$DOMAIN" --http-port "$PORT" --inactivity-timeout 60 $sec --identity server \
    >"$OUT/server-$mode.log" 2>&1 &
  SP=$!
  for i in $(seq 1 50); do curl -sf "$URL/readyz" >/dev/null && break; sleep 0.1; done
  rm -f "$OUT/ready"
  "$CAPTURE" --domain "$DOMAIN" --seconds 15 --needle "$ID" --ready-file "$OUT/ready" >"$OUT/capture-$mode.txt" 2>&1 &
  CP=$!
  for i in $(seq 1 50); do [ -f "$OUT/ready" ] && break; kill -0 $CP 2>/dev/null || break; sleep 0.1; done
  if [ ! -f "$OUT/ready" ]; then
    wait $CP; rc=$?
    kill -INT $SP; wait $SP
    [ $rc -eq 77 ] && { cat "$OUT/capture-$mode.txt"; exit 77; }
    fail "capture did not start: $(cat "$OUT/capture-$mode.txt")"
  fi
  if [ "$mode" = plain ]; then
    "$INTRUDER" --dds "$DDS" --domain "$DOMAIN" --id plain-client --seconds 8 >"$OUT/plain-client.txt" 2>&1 &
    IP=$!
  fi
  "$CLI" sim --vehicles 2 --duration 4 --id-prefix "$ID" --dds "$DDS" --domain "$DOMAIN" $sec --identity vehicle --connect-timeout 30 --json \
    >"$OUT/sim-$mode.json" 2>"$OUT/sim-$mode.err" || fail "$mode sim: $(tail -1 "$OUT/sim-$mode.err")"
  [ "$mode" = plain ] && wait $IP
  jq -e '.vehicles | all(.answered == .published and .published > 0)' "$OUT/sim-$mode.json" >/dev/null \
    || fail "$mode fleet not answered"
  kill -INT $SP; wait $SP; SP=
  wait $CP || fail "capture failed: $(cat "$OUT/capture-$mode.txt")"
  set -- $(cat "$OUT/capture-$mode.txt")  # packets N bytes B matches M
  packets=$2 matches=$6
  echo "$mode: $(cat "$OUT/capture-$mode.txt")"
}

run plain
[ "$packets" -ge 100 ] || fail "plain: only $packets packets captured"
[ "$matches" -gt 0 ] || fail "plain: no vehicle id in the unsecured capture (the capture does not work)"
grep -q "estimates 0 " "$OUT/plain-client.txt" && fail "plain: an unsecured client received no estimates: $(cat "$OUT/plain-client.txt")"
echo "plain client: $(cat "$OUT/plain-client.txt")"
run none "$OUT/pki-none"
[ "$matches" -gt 0 ] || fail "protection NONE: no vehicle id in the capture"
run encrypt "$OUT/pki"
[ "$packets" -ge 100 ] || fail "encrypt: only $packets packets captured"
[ "$matches" -eq 0 ] || fail "encrypt: $matches datagrams carry a plaintext vehicle id"
echo "ok: $DDS: vehicle ids in plaintext unsecured and with protection NONE, none with ENCRYPT"

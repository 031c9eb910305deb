#!/bin/sh
# Cyclone write batching (Internal/WriteBatch on server and clients): a load
# ramp of two levels — the second opens new sessions while the first fleet is
# still streaming — must answer every sample and end by itself. Without the
# low-rate writers' own flush, the opens of the second level waited forever in
# the control writer's batch.
# Usage: batch_check.sh SERVER_BIN TERRALOC_BIN DOMAIN OUTDIR
set -u
SERVER=$1 CLI=$2 DOMAIN=$3 OUT=$4
mkdir -p "$OUT"
export CYCLONEDDS_URI="${CYCLONEDDS_URI:?loopback configuration},<Internal><WriteBatch>true</WriteBatch></Internal>"
echo '{"status_interval_s":0,"sessions":{"inactivity_timeout_s":0}}' >"$OUT/config.json"
"$SERVER" --dds cyclone --domain "$DOMAIN" --no-http --config "$OUT/config.json" --log-level warn >"$OUT/server.log" 2>&1 &
SP=$!
fail() { echo "FAIL: $*"; kill -INT "$SP" 2>/dev/null; exit 1; }
sleep 1
# The ramp's saturation rule (p99 > 100 ms by default) must not end it: on a
# shared CI machine a 20-vehicle level's p99 can pass 100 ms, and this check is
# about every sample being answered, not about latency.
timeout 90 "$CLI" load --dds cyclone --domain "$DOMAIN" --levels 20,100 --seconds-per-level 2 --server-pid "$SP" \
  --max-p99-ms 10000 --max-loss 1 --json >"$OUT/load.json" 2>"$OUT/load.err" || fail "terraloc load did not finish (exit $?; $OUT/load.err)"
kill -INT "$SP"
wait "$SP" || fail "server exit status $? ($OUT/server.log)"
python3 - "$OUT/load.json" <<'PY' || exit 1
import json, sys
d = json.load(open(sys.argv[1]))
levels = d["levels"]
assert [l["vehicles"] for l in levels] == [20, 100], \
    f"levels run: {[(l['vehicles'], l.get('why_saturated', '')) for l in levels]}"
for l in levels:
    print(f"{l['vehicles']} vehicles: opened in {l['open_s']:.2f} s, sent {l['sent']}, answered {l['answered']}, lost {l['lost']}, p99 {l['latency_ms']['p99']:.2f} ms")
    assert l["sent"] >= 0.9 * l["vehicles"] * 100 * 2, f"{l['vehicles']} vehicles: only {l['sent']} samples sent"
    # Opening takes ~0.01 s; a control message stuck in a batch waits for
    # the client's 500 ms re-send, which again only leaves with a later flush.
    assert l["open_s"] < 5, f"{l['vehicles']} vehicles: opening took {l['open_s']:.1f} s"
    assert l["lost"] == 0 and l["answered"] == l["sent"], f"{l['vehicles']} vehicles: {l['lost']} lost"
print("PASS")
PY

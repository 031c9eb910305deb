#!/usr/bin/env bash
# Memory per idle session, A/B in one run: for each case a fresh
# terraloc-server on loopback, `terraloc load --idle-sessions` (known start,
# no samples), the server's RSS read after --idle-settle; writes
# OUT_DIR/idle_ab.md and OUT_DIR/idle-<name>.json. Bounded (time limits).
#
#   bench/idle_ab.sh OUT_DIR 'NAME|SERVER_BIN|cyclone|fastdds[|SESSIONS_JSON]' ...
#   SESSIONS_JSON: extra keys of the server's "sessions" section, e.g. "estimate_release_s": 0
#   SESSIONS=20000 STEP=5000 SETTLE_S=8 LIMIT_S=120 DOMAIN=200 HTTP_PORT=19060
#   LOAD=build/bin/terraloc (the measuring client, the same for every case) LOG_LEVEL=warn
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
source "$ROOT/bench/lib.sh"
OUT=${1:?usage: bench/idle_ab.sh OUT_DIR CASE...}
shift
SESSIONS=${SESSIONS:-20000}
STEP=${STEP:-5000}
SETTLE_S=${SETTLE_S:-8}
LIMIT_S=${LIMIT_S:-120}
DOMAIN=${DOMAIN:-200}
HTTP_PORT=${HTTP_PORT:-19060}
LOAD=${LOAD:-$ROOT/build/bin/terraloc}
LOG_LEVEL=${LOG_LEVEL:-warn}  # the servers' --log-level (info: also their malloc_trim lines)
mkdir -p "$OUT"
export CYCLONEDDS_URI=file://$ROOT/deploy/dds/cyclone-loopback.xml
export FASTRTPS_DEFAULT_PROFILES_FILE=$ROOT/deploy/dds/fastdds-loopback.xml
SRV_PID=
cleanup() { if [[ -n $SRV_PID ]]; then stop_pid "$SRV_PID" 100; fi; }
trap cleanup EXIT

md=$OUT/idle_ab.md
{
  echo "| case | server | sessions held | RSS before → after settling MB | per idle session (settled) | stop reason |"
  echo "|---|---|---|---|---|---|"
} > "$md"
for c in "$@"; do
  IFS='|' read -r name server vendor extra <<< "$c"
  cfg=$OUT/config-$name.json
  cat > "$cfg" <<JSON
{ "status_interval_s": 0, "http": { "port": $HTTP_PORT },
  "dds": { "writer_max_instances": 110000 },
  "sessions": { "inactivity_timeout_s": 0${extra:+, $extra} } }
JSON
  echo "== $name: $server ($vendor), $SESSIONS idle sessions" >&2
  "$server" --dds "$vendor" --domain "$DOMAIN" --config "$cfg" --log-level "$LOG_LEVEL" > "$OUT/server-$name.log" 2>&1 &
  SRV_PID=$!
  sleep 1
  timeout $((LIMIT_S + SETTLE_S + 60)) "$LOAD" load --dds "$vendor" --domain "$DOMAIN" --idle-sessions "$SESSIONS" \
    --idle-step "$STEP" --time-limit "$LIMIT_S" --idle-settle "$SETTLE_S" --server-pid "$SRV_PID" \
    --writer-max-instances 110000 --json > "$OUT/idle-$name.json" || echo "$name: load failed: $?" >&2
  stop_pid "$SRV_PID" 100
  SRV_PID=
  python3 - "$OUT/idle-$name.json" "$name" "$vendor" >> "$md" <<'PY' || echo "$name: no report" >&2
import json, sys
j = json.load(open(sys.argv[1]))
st = j["steps"]
base = st[0]["server_rss_mb"]
unsettled = next((s for s in reversed(st) if not s.get("settled")), st[-1])
last = st[-1]
n = j["sessions_held"]
per = (last["server_rss_mb"] - base) * 1024 * 1024 / n if n else 0
print(f"| {sys.argv[2]} | {sys.argv[3]} | {n:,.0f} | {base:.0f} → {unsettled['server_rss_mb']:.0f} → "
      f"{last['server_rss_mb']:.0f} | {per:,.0f} B | {j['stop_reason']} |")
PY
done
cat "$md"

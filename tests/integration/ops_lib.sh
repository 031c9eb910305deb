# Shared by the ops_*_check.sh scripts (sourced): fail(), and starting a
# terraloc-server with HTTP on $PORT and waiting until /readyz answers.
# Needs SERVER DDS DOMAIN PORT OUT set; sets SP (server pid), SIM (fleet pid).
# start_server's arguments go to the server after the common ones.
SIM=
fail() { echo "FAIL: $*"; kill -INT "$SP" 2>/dev/null; [ -n "$SIM" ] && kill "$SIM" 2>/dev/null; exit 1; }
start_server() {
  "$SERVER" --dds "$DDS" --domain "$DOMAIN" --http-port "$PORT" --inactivity-timeout 60 "$@" >"$OUT/server.log" 2>&1 &
  SP=$!
  for i in $(seq 1 50); do curl -sf "http://127.0.0.1:$PORT/readyz" >/dev/null && break; sleep 0.1; done
  # A ready answer may come from another run's server on the same port: ours
  # has logged that it is up (after binding its HTTP port).
  for i in $(seq 1 20); do grep -q "terraloc-server up" "$OUT/server.log" && break; sleep 0.1; done
  grep -q "terraloc-server up" "$OUT/server.log" || fail "server not up: $(tail -1 "$OUT/server.log")"
}

# A throwaway etcd on loopback for the sharding tests (sourced).
# start_etcd DIR CLIENT_PORT PEER_PORT [keep]: starts it (a fresh data
# directory unless `keep`), waits until it answers; sets ETCD_PID, ETCD_URL.
start_etcd() {
  command -v etcd >/dev/null 2>&1 || { echo "FAIL: etcd is not installed (scripts/setup installs etcd-server)"; exit 1; }
  [ "${4:-}" = keep ] || rm -rf "$1/etcd-data"
  mkdir -p "$1"
  etcd --name shard-test --data-dir "$1/etcd-data" \
    --listen-client-urls "http://127.0.0.1:$2" --advertise-client-urls "http://127.0.0.1:$2" \
    --listen-peer-urls "http://127.0.0.1:$3" --initial-advertise-peer-urls "http://127.0.0.1:$3" \
    --initial-cluster "shard-test=http://127.0.0.1:$3" >>"$1/etcd.log" 2>&1 &
  ETCD_PID=$!
  ETCD_URL="http://127.0.0.1:$2"
  for i in $(seq 1 100); do
    curl -sf -m 1 "$ETCD_URL/health" 2>/dev/null | grep -q '"health":"true"' && return 0
    kill -0 "$ETCD_PID" 2>/dev/null || break
    sleep 0.1
  done
  echo "FAIL: etcd on port $2 did not come up: $(tail -3 "$1/etcd.log")"
  kill -9 "$ETCD_PID" 2>/dev/null
  exit 1
}

# Shell helpers shared by the bench scripts (sourced, bash).

# stop_pid PID [TENTHS]: SIGINT, wait up to TENTHS x 0.1 s (default 50) for
# the process to exit, then SIGKILL; reaps it.
stop_pid() {
  local pid=$1 tenths=${2:-50}
  kill -INT "$pid" 2>/dev/null || true
  for _ in $(seq 1 "$tenths"); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  kill -KILL "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
}

# ddsperf_one_way DOMAIN OUT_DIR: Cyclone's ddsperf, reliable 64-byte samples
# one way for 10 s (with the caller's CYCLONEDDS_URI), the physical reference
# of the load tables -> OUT_DIR/ddsperf-{sub,pub}.txt.
ddsperf_one_way() {
  timeout 20 ddsperf -i "$1" -D 12 sub > "$2/ddsperf-sub.txt" 2>&1 &
  local sub=$!
  sleep 1
  timeout 20 ddsperf -i "$1" -D 10 pub size 64 > "$2/ddsperf-pub.txt" 2>&1 || true
  wait "$sub" || true
}

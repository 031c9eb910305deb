# terraloc-server configuration for a deployed server (systemd unit, container
# image, Kubernetes StatefulSet all read this one file; the tests load it too:
# tests/integration/deploy_check.sh). Every key is optional; unknown keys and
# wrong types are refused at start with the key named. Keys: docs/SERVICE.md.
# Check a changed copy with:  terraloc-server --config FILE --check-config

# The region's terrain attitude database (terraloc map synth|import-survey);
# "builtin" is the embedded 3x3-block demonstration network.
map: builtin

# Empty: "<hostname>-<pid>"; in Kubernetes the pod name is passed with
# --server-id (stable across restarts of a StatefulSet pod).
server_id: ""

dds:
  vendor: cyclone          # cyclone | fastdds (clients may use either)
  domain: 0
  history_depth: 1000
  # Answers kept per vehicle for retransmission; 0 = history_depth (1000).
  # Cyclone: 8 B per slot per vehicle while the vehicle answers (released
  # after sessions.estimate_release_s without samples).
  estimate_depth: 0
  take_batch: 512
  receive_coalesce_us: 0  # > 0 trades latency for larger takes at high rates
  control_depth: 16
  # One instance per vehicle on each writer; sized above the vehicles one
  # server sustains (docs/PERFORMANCE.md: ~1000 at 100 Hz on 2 cores with WriteBatch).
  writer_max_instances: 2000
  # Fleet batches from gateways (AttitudeBatch in, EstimateBatch out;
  # docs/SERVICE.md); the per-vehicle topics are served either way. Not with security.
  batch: false

sessions:
  workers: 2
  queue_capacity: 16384
  inactivity_timeout_s: 30
  # Release a silent session's estimate writer instance after this long (and
  # an unanswered or ended one at once); 0 = never. Cyclone frees ~8 kB per
  # idle vehicle with it (docs/PERFORMANCE.md, "Memory per idle session").
  estimate_release_s: 2
  open_on_first_sample: true
  default_sensor: HG1700
  default_mode: direct
  default_rate_hz: 100

status_interval_s: 30

http:
  enabled: true
  # Probes and Prometheus scrape this port. Bind to the pod / host address in
  # production; the tests override it with --http-address 127.0.0.1.
  address: 0.0.0.0
  port: 8642

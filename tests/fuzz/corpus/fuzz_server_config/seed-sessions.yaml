map: builtin
server_id: 'edge-1'
dds:
  vendor: cyclone
  domain: 9
sessions:
  workers: 2
  inactivity_timeout_s: 12.5
  default_sensor: Landmark30
  default_mode: strapdown
tracker:
  estimate_bias: true
http: {enabled: false, port: 0}

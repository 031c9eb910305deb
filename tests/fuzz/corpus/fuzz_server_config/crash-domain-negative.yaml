dds:
  domain: -1
http:
  port: 1e30

# pbd services' configuration for one host (keys: docs/configuration.md).
dds:
  domain: 0
log:
  format: text
  level: info
health:
  period_s: 0.5
gateway:
  listen_address: 127.0.0.1
  listen_port: 8080
  down_after_s: 2.0

# Shared by every service; each service's own file (config/<service>.yaml) and NOCODE_* variables override it.
cell: cell1            # topic namespace of this work cell: nocode/v1/<cell>/...
heartbeat_s: 5
log_level: INFO
bus:
  host: 127.0.0.1
  port: 18830          # the local broker of make demo / make run (docker-compose sets broker:1883)
  keepalive_s: 15
  reconnect_min_s: 1
  reconnect_max_s: 10
  max_payload_bytes: 262144

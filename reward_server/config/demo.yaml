# tevir-server config for the README demo: non-learned pixel encoder, plans from a recorded
# demonstration. Every key is described in docs/operations.md.
server_id: tevir-demo
dds:
  domain_id: 0
  interface: lo        # loopback only; name a real interface to serve a network
views: [left, top, close]
image: {width: 64, height: 64}
encoder: {kind: pixels, side: 16}
plan_source:
  kind: demo
  horizon: 8
  demos:
    default: ../../build/demo/drawer-open   # written by: tevir-play make-demo
workers: 2
limits:
  max_episodes: 256
  task_wait_s: 2.0
  idle_timeout_s: 60
heartbeat_s: 1.0
log_level: info

# Two marrt-server replicas behind nginx, a gRPC load balancer with session affinity (every
# stream of one session carries x-marrt-session; nginx hashes on it: compose/nginx.conf), and a
# demo client that streams a rendered orbit through the balancer.
#   podman-compose -f deploy/compose.yaml up --build      (or: docker compose -f deploy/compose.yaml up --build)
#   marrt-client --server 127.0.0.1:50051 ...              (from the host, through the balancer)
#   http://127.0.0.1:8080/?session=ID&camera=NAME          (the browser client, through the balancer)
# Stopping a replica (podman-compose stop marrt-1) drains it: its clients are told, reconnect
# through the balancer and carry on on the other one.
name: marrt

x-replica: &replica
  image: marrt:dev
  build:
    context: ..
    dockerfile: deploy/Dockerfile
  command: ["--shutdown-grace-s", "10", "--max-sessions", "8"]
  stop_grace_period: 15s
  read_only: true
  tmpfs: [/tmp]
  environment:
    XDG_CACHE_HOME: /tmp/cache
  healthcheck:
    test: ["CMD", "marrt-entrypoint", "health"]
    interval: 10s
    timeout: 3s
    start_period: 5s

services:
  marrt-1:
    <<: *replica
    hostname: marrt-1
  marrt-2:
    <<: *replica
    hostname: marrt-2

  balancer:
    image: marrt-balancer:dev
    build:
      context: ..
      dockerfile: deploy/compose/balancer.Dockerfile
    read_only: true
    tmpfs: [/tmp]
    ports:
      - "127.0.0.1:50051:50051"
      - "127.0.0.1:8080:8080"
    depends_on: [marrt-1, marrt-2]

  demo-client:
    image: marrt:dev
    entrypoint: ["marrt-client"]
    command: ["--server", "balancer:50051", "--source", "synthetic:orbit", "--frames", "300", "--size", "640x480",
              "--fps", "30", "--session", "demo"]
    depends_on: [balancer]
    profiles: [demo]

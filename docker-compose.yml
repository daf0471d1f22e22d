# The stack in containers: the router plus one container per process of configs/stack.yaml
# (the plant, then `services`). One image, the same configs mounted read-only. Containers are
# Zenoh clients of the router over the compose network; only the dashboard is published, and
# only on the host's loopback. Every process logs in to the router with the Zenoh credentials
# file (the secret below; docs/security.md), and the router enforces each role's rights. tests/unit/shared/test_compose.py keeps this file in step with the stack;
# tests/integration/test_compose_topology.py runs it, without an engine, as namespaces on one bridge.
x-service: &service
  image: thrustwalk:latest
  build: .
  entrypoint: ["thrustwalk", "service"]
  depends_on:  # a Zenoh client fails at start when the router does not listen yet
    router:
      condition: service_healthy
  volumes:
    - ./configs:/app/configs:ro
  secrets: [thrustwalk_zenoh_credentials]  # at /run/secrets/, where shared.config.zenoh_auth looks
  restart: unless-stopped
  ulimits:  # what the image's user needs for configs/stack.yaml's `scheduling` (else it says so)
    rtprio: 99  # SCHED_FIFO for the control chain
    nice: 25    # nice down to -5 (20 - 25), its fallback
  environment: &env
    THRUSTWALK_SET: "lockstep.enabled=false;zenoh.router_endpoint=tcp/router:7447;zenoh.mode=client"
    OPENBLAS_NUM_THREADS: "1"  # as the launcher sets it (shared/launcher.py)
    OMP_NUM_THREADS: "1"
    MKL_NUM_THREADS: "1"

x-health: &health
  interval: 10s
  timeout: 8s
  retries: 3
  start_period: 30s

services:
  router:
    <<: *service
    depends_on: {}
    command: [router]
    environment:
      <<: *env
      THRUSTWALK_SET: "zenoh.router_endpoint=tcp/0.0.0.0:7447"
    healthcheck:
      <<: *health
      test: ["CMD", "thrustwalk", "status", "--only", "router", "--set", "zenoh.router_endpoint=tcp/127.0.0.1:7447"]

  sim:
    <<: *service
    command: [sim]
    healthcheck:
      <<: *health
      test: ["CMD", "thrustwalk", "status", "--only", "sim"]

  gait:
    <<: *service
    command: [gait]
    healthcheck:
      <<: *health
      test: ["CMD", "thrustwalk", "status", "--only", "gait"]

  crd:
    <<: *service
    command: [crd]
    healthcheck:
      <<: *health
      test: ["CMD", "thrustwalk", "status", "--only", "crd"]

  mpc:
    <<: *service
    command: [mpc]
    healthcheck:
      <<: *health
      test: ["CMD", "thrustwalk", "status", "--only", "mpc"]

  recorder:
    <<: *service
    command: [recorder]
    volumes:
      - ./configs:/app/configs:ro
      - ./recordings:/app/recordings
    healthcheck:
      <<: *health
      test: ["CMD", "thrustwalk", "status", "--only", "recorder"]

  dashboard:
    <<: *service
    command: [dashboard]
    environment:
      <<: *env
      # every interface of the container, published on the host's loopback only: controls on
      THRUSTWALK_SET: "lockstep.enabled=false;zenoh.router_endpoint=tcp/router:7447;zenoh.mode=client;dashboard.host=0.0.0.0;dashboard.controls=on"
    ports:
      - "127.0.0.1:8080:8080"
    healthcheck:
      <<: *health
      test: ["CMD", "thrustwalk", "status", "--only", "dashboard"]

secrets:
  thrustwalk_zenoh_credentials:  # readable by the image's user (docs/security.md)
    file: ${THRUSTWALK_ZENOH_CREDENTIALS:-~/.config/thrustwalk/zenoh_credentials.yml}

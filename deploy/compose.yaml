# pushlab on one Docker host: a Zenoh router (zenohd) and the services as its clients over
# mutual TLS. Before the first `docker compose -f deploy/compose.yaml up`:
#   deploy/zenoh/make-certs.sh            # lab CA + router/service/viewer certificates
# Published on the host's loopback only: the router (7447, TLS) and the classifier REST (8000).
# More sims: copy a sim-N service with its own --robot id (robot ids are key chunks).
name: pushlab

x-pushlab: &pushlab
  image: pushlab:0.1
  build:
    context: ..
    dockerfile: deploy/Dockerfile
  restart: unless-stopped
  init: true
  depends_on:
    zenoh:
      condition: service_healthy
  volumes:
    - ./zenoh/client.json5:/etc/pushlab/zenoh.json5:ro
    - ./zenoh/tls:/etc/zenoh/tls:ro
  environment:
    ZENOH_CONFIG: /etc/pushlab/zenoh.json5

services:
  zenoh:
    image: eclipse/zenoh:1.10.2
    hostname: zenoh
    restart: unless-stopped
    init: true
    command: ["-c", "/etc/zenoh/router.json5"]
    volumes:
      - ./zenoh/router.json5:/etc/zenoh/router.json5:ro
      - ./zenoh/tls:/etc/zenoh/tls:ro
    ports:
      - "127.0.0.1:7447:7447"
    healthcheck:
      # the REST plugin serves the admin space on the router's own loopback (router.json5)
      test: ["CMD", "wget", "-q", "-O", "-", "http://127.0.0.1:8000/@/*/router"]
      interval: 10s
      timeout: 3s
      retries: 5
      start_period: 5s

  sim-1:
    <<: *pushlab
    hostname: sim-1
    command: ["serve", "sim", "--robot", "sim-1", "--bodies-hz", "50"]
    healthcheck:
      test: ["CMD", "python", "-m", "pushlab.health", "live", "--role", "sim", "--robot", "sim-1"]
      interval: 15s
      timeout: 10s
      retries: 3
      start_period: 20s

  sim-2:
    <<: *pushlab
    hostname: sim-2
    command: ["serve", "sim", "--robot", "sim-2", "--bodies-hz", "50"]
    healthcheck:
      test: ["CMD", "python", "-m", "pushlab.health", "live", "--role", "sim", "--robot", "sim-2"]
      interval: 15s
      timeout: 10s
      retries: 3
      start_period: 20s

  controller:
    <<: *pushlab
    hostname: controller
    command: ["serve", "controller", "--all"]
    healthcheck:
      test: ["CMD", "python", "-m", "pushlab.health", "live", "--role", "controller"]
      interval: 15s
      timeout: 10s
      retries: 3
      start_period: 20s

  classifier:
    <<: *pushlab
    hostname: classifier
    # binds the container's own hostname (its address on the compose network)
    command: ["serve", "classifier", "--host", "classifier", "--port", "8000", "--models", "/data/models"]
    volumes:
      - ./zenoh/client.json5:/etc/pushlab/zenoh.json5:ro
      - ./zenoh/tls:/etc/zenoh/tls:ro
      - models:/data/models
      - datasets:/data/datasets
    ports:
      - "127.0.0.1:8000:8000"
    healthcheck:
      test: ["CMD", "python", "-m", "pushlab.health", "http", "http://classifier:8000/livez"]
      interval: 15s
      timeout: 5s
      retries: 3
      start_period: 20s

  recorder:
    <<: *pushlab
    hostname: recorder
    command: ["serve", "recorder", "--out", "/data/recordings"]
    volumes:
      - ./zenoh/client.json5:/etc/pushlab/zenoh.json5:ro
      - ./zenoh/tls:/etc/zenoh/tls:ro
      - recordings:/data/recordings
    healthcheck:
      test: ["CMD", "python", "-m", "pushlab.health", "live", "--role", "recorder"]
      interval: 15s
      timeout: 10s
      retries: 3
      start_period: 20s

  # One-off jobs (not started by `up`): `docker compose -f deploy/compose.yaml run --rm train`
  dataset:
    <<: *pushlab
    profiles: ["jobs"]
    restart: "no"
    command: ["dataset", "generate", "--kind", "push", "--out", "/data/datasets/push", "--trials", "200",
              "--workers", "2", "--json"]
    volumes:
      - datasets:/data/datasets

  train:
    <<: *pushlab
    profiles: ["jobs"]
    restart: "no"
    command: ["train", "--task", "push", "--dataset", "/data/datasets/push", "--models", "/data/models", "--json"]
    volumes:
      - datasets:/data/datasets
      - models:/data/models

volumes:
  models:
  recordings:
  datasets:

# pushlab on one Docker host: a Zenoh router (zenohd) and the services as its clients over
# mutual TLS (no plain-TCP listener). Before the first `docker compose -f deploy/compose.yaml up`:
#   deploy/zenoh/make-certs.sh            # lab CA + one certificate per identity (never committed)
# Each container mounts the CA and only its own identity's certificate and key, as
# /etc/zenoh/tls/identity.pem and identity-key.pem (deploy/zenoh/client.json5); the router's
# access control (deploy/zenoh/router.json5) lets each identity do its job only. Operators and
# viewers on the host use client.json5 with operator.pem / viewer.pem and `tls/localhost:7447`
# (the router certificate names `localhost` when make-certs.sh is given it).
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
  environment:
    ZENOH_CONFIG: /etc/pushlab/zenoh.json5

# the Zenoh client config, the CA, and one identity's certificate and key
x-tls-sim: &tls-sim
  - ./zenoh/client.json5:/etc/pushlab/zenoh.json5:ro
  - ./zenoh/tls/ca.pem:/etc/zenoh/tls/ca.pem:ro
  - ./zenoh/tls/sim.pem:/etc/zenoh/tls/identity.pem:ro
  - ./zenoh/tls/sim-key.pem:/etc/zenoh/tls/identity-key.pem:ro

services:
  zenoh:
    image: eclipse/zenoh:1.10.2
    hostname: zenoh
    restart: unless-stopped
    init: true
    command: ["-c", "/etc/zenoh/router.json5"]
    volumes:
      - ./zenoh/router.json5:/etc/zenoh/router.json5:ro
      - ./zenoh/tls/ca.pem:/etc/zenoh/tls/ca.pem:ro
      - ./zenoh/tls/router.pem:/etc/zenoh/tls/router.pem:ro
      - ./zenoh/tls/router-key.pem:/etc/zenoh/tls/router-key.pem:ro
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
    volumes: *tls-sim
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
    volumes: *tls-sim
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
    volumes:
      - ./zenoh/client.json5:/etc/pushlab/zenoh.json5:ro
      - ./zenoh/tls/ca.pem:/etc/zenoh/tls/ca.pem:ro
      - ./zenoh/tls/controller.pem:/etc/zenoh/tls/identity.pem:ro
      - ./zenoh/tls/controller-key.pem:/etc/zenoh/tls/identity-key.pem:ro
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
      - ./zenoh/tls/ca.pem:/etc/zenoh/tls/ca.pem:ro
      - ./zenoh/tls/classifier.pem:/etc/zenoh/tls/identity.pem:ro
      - ./zenoh/tls/classifier-key.pem:/etc/zenoh/tls/identity-key.pem:ro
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
      - ./zenoh/tls/ca.pem:/etc/zenoh/tls/ca.pem:ro
      - ./zenoh/tls/recorder.pem:/etc/zenoh/tls/identity.pem:ro
      - ./zenoh/tls/recorder-key.pem:/etc/zenoh/tls/identity-key.pem:ro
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

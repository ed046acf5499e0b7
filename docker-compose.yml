# The distributed AdaptPNP stack: Redis, the four HTTP services and the Celery workers.
#   cp .env.example .env        # then set the three secrets in it (see the file)
#   docker compose up --build
#   docker compose up --build --scale twin-worker=4     # more sampling workers
# The gateway answers on http://127.0.0.1:8000 (GATEWAY_BIND / GATEWAY_PUBLISH_PORT change that) and wants
# `Authorization: Bearer <one of GATEWAY_API_KEYS>`; nothing else is published. docs/compose.md has the rest.
#
# One file for compose v1 (docker-compose 1.29) and v2 (`docker compose`): it has no top-level `name:`
# (v1 rejects it); the project name comes from COMPOSE_PROJECT_NAME (.env.example sets adaptpnp) or the
# directory. scripts/compose-smoke runs this file, unchanged, in CI (v1 1.29.2 on Debian's docker.io 20.10).

x-image: &image
  build:
    context: .
    args:
      BASE_IMAGE: ${BASE_IMAGE:-python:3.11-slim}
  image: ${ADAPTPNP_IMAGE:-adaptpnp:latest}
  restart: unless-stopped
  # docker-init (tini) is PID 1: it forwards SIGTERM to the service and reaps orphans. Every process
  # here stops on SIGTERM by itself; stop_grace_period only bounds how long that may take.
  init: true
  stop_grace_period: 30s
  networks: [backend]

x-healthcheck: &healthcheck
  interval: 5s
  timeout: 5s
  retries: 24

x-redis-healthy: &redis-healthy
  redis:
    condition: service_healthy

# Every client of Redis gets its URL with the password (use a URL-safe password: hex, say).
x-redis-url: &redis-url redis://:${REDIS_PASSWORD:?set REDIS_PASSWORD (see .env.example)}@redis:6379/0

services:
  redis:
    image: ${REDIS_IMAGE:-redis:7-alpine}
    # The same flags work on the official image and on Debian's redis-server (which keeps protected mode
    # on by default): listen on the container's interfaces (only the backend network reaches them),
    # require the password, and persist every write to the append-only file in the redis-data volume.
    # The password is expanded by the shell, not written into the file; Redis overwrites its process title.
    user: redis
    command:
      - sh
      - -c
      - >-
        exec redis-server --bind 0.0.0.0 --port 6379 --protected-mode no --requirepass "$$REDIS_PASSWORD"
        --appendonly yes --appendfsync everysec --save '' --dir /data
    environment:
      REDIS_PASSWORD: ${REDIS_PASSWORD:?set REDIS_PASSWORD (see .env.example)}
    volumes: ["redis-data:/data"]
    restart: unless-stopped
    stop_grace_period: 30s
    networks: [backend]
    healthcheck:
      # Ready = answers a command after authenticating (redis-cli reads the password from REDISCLI_AUTH).
      test: ["CMD-SHELL", "REDISCLI_AUTH=\"$$REDIS_PASSWORD\" redis-cli -h 127.0.0.1 ping | grep -qx PONG"]
      <<: *healthcheck

  planner:
    <<: *image
    command: ["adaptpnp", "serve", "planner", "--host", "0.0.0.0"]
    environment:
      PLANNER_PORT: "8001"
      PLANNER_BACKEND: ${PLANNER_BACKEND:-offline}
      PLANNER_OPENAI_BASE_URL: ${PLANNER_OPENAI_BASE_URL:-https://api.openai.com/v1}
      PLANNER_OPENAI_MODEL: ${PLANNER_OPENAI_MODEL:-gpt-4o}
      OPENAI_API_KEY: ${OPENAI_API_KEY:-}
      ADAPTPNP_INTERNAL_TOKEN: ${ADAPTPNP_INTERNAL_TOKEN:?set ADAPTPNP_INTERNAL_TOKEN (see .env.example)}
    # egress: the only way out, for a hosted VLM (PLANNER_BACKEND=openai); nothing is published on it.
    networks: [backend, egress]
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8001/readyz', timeout=4)"]
      <<: *healthcheck

  executor:
    <<: *image
    command: ["adaptpnp", "serve", "executor", "--host", "0.0.0.0"]
    environment:
      EXECUTOR_PORT: "8003"
      ADAPTPNP_INTERNAL_TOKEN: ${ADAPTPNP_INTERNAL_TOKEN:?set ADAPTPNP_INTERNAL_TOKEN (see .env.example)}
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8003/readyz', timeout=4)"]
      <<: *healthcheck

  twin:
    <<: *image
    command: ["adaptpnp", "serve", "twin", "--host", "0.0.0.0"]
    environment:
      TWIN_PORT: "8002"
      TWIN_MODE: celery
      REDIS_URL: *redis-url
      ADAPTPNP_INTERNAL_TOKEN: ${ADAPTPNP_INTERNAL_TOKEN:?set ADAPTPNP_INTERNAL_TOKEN (see .env.example)}
    depends_on: *redis-healthy
    healthcheck:
      # /readyz in celery mode: Redis answers and at least one twin-worker answers a ping.
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8002/readyz', timeout=4)"]
      <<: *healthcheck

  # Scale with --scale twin-worker=N; each container runs one prefork pool (recycled children).
  twin-worker:
    <<: *image
    command: ["celery", "-A", "services.twin.worker", "worker", "-Q", "twin", "--pool", "prefork", "-c", "1", "--loglevel", "INFO"]
    environment:
      REDIS_URL: *redis-url
    depends_on: *redis-healthy
    healthcheck:
      # Ready = this worker answers a broadcast ping through the broker (a Python start-up: not too often).
      test: ["CMD-SHELL", "celery -A services.twin.worker inspect ping --timeout 5 -d celery@$$HOSTNAME >/dev/null"]
      interval: 15s
      timeout: 20s
      retries: 5
      start_period: 60s

  gateway:
    <<: *image
    command: ["adaptpnp", "serve", "gateway", "--host", "0.0.0.0"]
    environment: &gateway-env
      GATEWAY_PORT: "8000"
      REDIS_URL: *redis-url
      GATEWAY_PLANNER_URL: http://planner:8001
      GATEWAY_TWIN_URL: http://twin:8002
      GATEWAY_EXECUTOR_URL: http://executor:8003
      GATEWAY_ARTIFACT_DIR: /data/artifacts
      GATEWAY_API_KEYS: ${GATEWAY_API_KEYS:?set GATEWAY_API_KEYS (see .env.example)}
      ADAPTPNP_INTERNAL_TOKEN: ${ADAPTPNP_INTERNAL_TOKEN:?set ADAPTPNP_INTERNAL_TOKEN (see .env.example)}
    # The only published port, on loopback unless GATEWAY_BIND says otherwise.
    ports: ["${GATEWAY_BIND:-127.0.0.1}:${GATEWAY_PUBLISH_PORT:-8000}:8000"]
    volumes: ["artifacts:/data/artifacts"]
    networks: [backend, frontend]
    depends_on:
      redis:
        condition: service_healthy
      planner:
        condition: service_healthy
      twin:
        condition: service_healthy
      executor:
        condition: service_healthy
    healthcheck:
      # /readyz: Redis and the planner, twin and executor answer (it stays open without an API key).
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=4)"]
      <<: *healthcheck

  gateway-worker:
    <<: *image
    command: ["celery", "-A", "services.gateway.worker", "worker", "-Q", "episodes", "--pool", "prefork", "-c", "1", "--loglevel", "INFO"]
    environment: *gateway-env
    volumes: ["artifacts:/data/artifacts"]
    depends_on:
      redis:
        condition: service_healthy
      gateway:
        condition: service_healthy
    healthcheck:
      test: ["CMD-SHELL", "celery -A services.gateway.worker inspect ping --timeout 5 -d celery@$$HOSTNAME >/dev/null"]
      interval: 15s
      timeout: 20s
      retries: 5
      start_period: 60s

networks:
  # Redis and every service; no route out of it, and nothing on it is published.
  backend:
    internal: true
  # The gateway's published port.
  frontend: {}
  # The planner's way to a hosted VLM.
  egress: {}

volumes:
  artifacts:
  redis-data:

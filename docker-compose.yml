# The distributed AdaptPNP stack: Redis, the four HTTP services and the Celery workers.
#   docker compose up --build
#   docker compose up --build --scale twin-worker=4     # more sampling workers
# The gateway answers on http://localhost:8000 (see README.md).
name: adaptpnp

x-image: &image
  build: .
  image: adaptpnp:latest
  restart: unless-stopped

x-redis-healthy: &redis-healthy
  redis:
    condition: service_healthy

services:
  redis:
    image: redis:7-alpine
    command: ["redis-server", "--save", "", "--appendonly", "no"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10

  planner:
    <<: *image
    command: ["adaptpnp", "serve", "planner", "--host", "0.0.0.0"]
    environment:
      PLANNER_PORT: "8001"
      PLANNER_BACKEND: ${PLANNER_BACKEND:-offline}
      PLANNER_OPENAI_BASE_URL: ${PLANNER_OPENAI_BASE_URL:-https://api.openai.com/v1}
      PLANNER_OPENAI_MODEL: ${PLANNER_OPENAI_MODEL:-gpt-4o}
      OPENAI_API_KEY: ${OPENAI_API_KEY:-}
    ports: ["8001:8001"]
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8001/healthz', timeout=3)"]
      interval: 5s
      timeout: 5s
      retries: 20

  executor:
    <<: *image
    command: ["adaptpnp", "serve", "executor", "--host", "0.0.0.0"]
    environment:
      EXECUTOR_PORT: "8003"
    ports: ["8003:8003"]
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8003/healthz', timeout=3)"]
      interval: 5s
      timeout: 5s
      retries: 20

  twin:
    <<: *image
    command: ["adaptpnp", "serve", "twin", "--host", "0.0.0.0"]
    environment:
      TWIN_PORT: "8002"
      TWIN_MODE: celery
      REDIS_URL: redis://redis:6379/0
    ports: ["8002:8002"]
    depends_on: *redis-healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8002/healthz', timeout=3)"]
      interval: 5s
      timeout: 5s
      retries: 20

  # Scale with --scale twin-worker=N; each container runs one prefork pool (recycled children).
  twin-worker:
    <<: *image
    command: ["celery", "-A", "services.twin.worker", "worker", "-Q", "twin", "--pool", "prefork", "-c", "1", "--loglevel", "INFO"]
    environment:
      REDIS_URL: redis://redis:6379/0
    depends_on: *redis-healthy

  gateway:
    <<: *image
    command: ["adaptpnp", "serve", "gateway", "--host", "0.0.0.0"]
    environment: &gateway-env
      GATEWAY_PORT: "8000"
      REDIS_URL: redis://redis:6379/0
      GATEWAY_PLANNER_URL: http://planner:8001
      GATEWAY_TWIN_URL: http://twin:8002
      GATEWAY_EXECUTOR_URL: http://executor:8003
      GATEWAY_ARTIFACT_DIR: /data/artifacts
    ports: ["8000:8000"]
    volumes: ["artifacts:/data/artifacts"]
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
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=3)"]
      interval: 5s
      timeout: 5s
      retries: 20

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

volumes:
  artifacts:

# One image for every AdaptPNP service and worker; docker-compose.yml picks the command.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1

# pybullet builds from source on some platforms: keep a compiler available for the install.
RUN apt-get update && apt-get install -y --no-install-recommends build-essential \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /app
COPY pyproject.toml README.md ./
COPY adaptpnp ./adaptpnp
COPY services ./services
RUN pip install . && useradd --create-home --uid 10001 adaptpnp && mkdir -p /data/artifacts \
    && chown adaptpnp /data/artifacts
USER adaptpnp

EXPOSE 8000 8001 8002 8003
CMD ["adaptpnp", "serve", "gateway", "--host", "0.0.0.0"]

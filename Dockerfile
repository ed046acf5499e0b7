# One image for every AdaptPNP service and worker; docker-compose.yml picks the command.
#
# BASE_IMAGE defaults to the official Python image. Any Debian-like image with python3 (3.11) and its
# venv module works: CI builds one with mmdebstrap from the machine's own apt sources, since no
# container registry is reachable there (scripts/compose-smoke, docs/compose.md).
ARG BASE_IMAGE=python:3.11-slim
FROM ${BASE_IMAGE}

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PATH=/opt/venv/bin:$PATH

WORKDIR /app
# An optional wheelhouse: when the build context has a .wheelhouse/ directory of wheels (the smoke test
# puts one there, built on the host), everything installs from it with no network; otherwise from PyPI.
# pyproject.toml is listed so the COPY has a source when there is no wheelhouse. The dependencies install in
# a layer of their own, before the source is copied, so a source change rebuilds only the last step.
COPY pyproject.toml .wheelhouse* /tmp/wheelhouse/

# A compiler only when a package must be built from source and no wheel was supplied (pybullet on some
# platforms); a base image that already has gcc, or a wheelhouse, skips the apt step (and the network).
RUN set -eu; \
    python3 -m venv /opt/venv; \
    if ls /tmp/wheelhouse/*.whl >/dev/null 2>&1; then \
        pip install --no-index /tmp/wheelhouse/*.whl; \
    elif ! command -v gcc >/dev/null; then \
        apt-get update && apt-get install -y --no-install-recommends build-essential \
        && rm -rf /var/lib/apt/lists/*; \
    fi

COPY pyproject.toml README.md ./
COPY adaptpnp ./adaptpnp
COPY services ./services
COPY adaptpnp_cli ./adaptpnp_cli
RUN set -eu; \
    if ls /tmp/wheelhouse/*.whl >/dev/null 2>&1; then \
        pip install --no-index --find-links /tmp/wheelhouse --no-build-isolation . ; \
    else \
        pip install . ; \
    fi; \
    rm -rf /tmp/wheelhouse; \
    (getent passwd adaptpnp >/dev/null || useradd --create-home --uid 10001 adaptpnp); \
    mkdir -p /data/artifacts && chown adaptpnp /data/artifacts
USER adaptpnp

EXPOSE 8000 8001 8002 8003
CMD ["adaptpnp", "serve", "gateway", "--host", "0.0.0.0"]

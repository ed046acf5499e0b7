"""Settings of the gateway service (environment variables ``GATEWAY_*``)."""

from __future__ import annotations

from pydantic import AliasChoices, Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict

from services.common.limits import DEFAULT_MAX_BODY_BYTES


class GatewaySettings(BaseSettings):
    """Gateway configuration. Every field can be set as ``GATEWAY_<NAME>`` (the Redis URL also as ``REDIS_URL``)."""

    model_config = SettingsConfigDict(env_prefix="GATEWAY_", extra="ignore", populate_by_name=True)

    host: str = Field(default="127.0.0.1", description="Interface the HTTP server binds to.")
    port: int = Field(default=8000, ge=1, le=65535, description="Port of the HTTP server.")
    api_keys: SecretStr = Field(
        default=SecretStr(""),
        description="Comma-separated API keys clients send as `Authorization: Bearer <key>`; each key sees only "
        "the tasks it created. Unset (and no key file): the API is open, which the gateway allows only on loopback.",
    )
    api_keys_file: str | None = Field(
        default=None,
        description="File of accepted keys stored hashed: one `sha256:<hex digest of the key>` per line (`#` "
        "comments), as `adaptpnp api-key` prints; used together with GATEWAY_API_KEYS.",
    )
    rate_limit_per_min: int = Field(
        default=60,
        ge=0,
        description="Task submissions (POST /v1/tasks) one API key may make per minute (fixed one-minute windows "
        "in Redis); beyond it 429 with Retry-After. 0: unlimited. Applies only when API keys are configured.",
    )
    max_active_tasks: int = Field(
        default=8,
        ge=0,
        description="Queued or running tasks one API key may have at once; a further POST /v1/tasks is answered 429 "
        "with Retry-After. 0: unbounded. Applies only when API keys are configured.",
    )
    planner_url: str = Field(default="http://127.0.0.1:8001", description="Base URL of the planner service.")
    twin_url: str = Field(default="http://127.0.0.1:8002", description="Base URL of the twin service.")
    executor_url: str = Field(default="http://127.0.0.1:8003", description="Base URL of the executor service.")
    redis_url: str = Field(
        default="redis://127.0.0.1:6379/0",
        validation_alias=AliasChoices("GATEWAY_REDIS_URL", "REDIS_URL", "redis_url"),
        description="Redis holding task, job and event records; also the Celery broker and result backend.",
    )
    key_prefix: str = Field(
        default="adaptpnp",
        pattern=r"^[A-Za-z0-9_.-]{1,64}$",
        description="Prefix of every Redis key the gateway writes, so several stacks can share one Redis.",
    )
    max_body_bytes: int = Field(
        default=DEFAULT_MAX_BODY_BYTES, ge=1024, description="Largest request body accepted; bigger ones get 413."
    )
    artifact_dir: str = Field(
        default="var/artifacts",
        description="Directory where observation and candidate images are written, one sub-directory per task.",
    )
    event_ttl_s: int = Field(
        default=7 * 24 * 3600,
        ge=60,
        description="Seconds a task's event stream and job outputs are kept after they are written or it finishes.",
    )
    idempotency_ttl_s: int = Field(default=24 * 3600, ge=60, description="Seconds an Idempotency-Key is remembered.")
    job_time_limit_s: int = Field(
        default=1800,
        ge=30,
        description="Hard time limit of one episode job in a Celery worker, seconds; the soft limit is 30 s less and "
        "the Redis visibility timeout is set above it so a running job is never redelivered while alive.",
    )
    worker_max_tasks_per_child: int = Field(
        default=50, ge=1, description="Jobs a Celery worker process runs before it is replaced (bounds leaks)."
    )
    sse_heartbeat_s: float = Field(
        default=15.0, gt=0, le=300, description="Seconds between heartbeat comments on an idle event stream."
    )
    planning_budget_s: float = Field(
        default=600.0,
        gt=0,
        le=86400,
        description="Total wall time all planner calls of one task (plans, reflections, selections, groundings "
        "over every attempt) may take, seconds; when spent the task fails with error code 'timeout' and a message "
        "saying so (no reflection follows). PLANNER_BUDGET_S bounds a single planner call.",
    )
    job_lease_s: float = Field(
        default=30.0,
        ge=3,
        le=3600,
        description="Seconds a running job's lease lasts; its worker renews it every third of that. A job whose "
        "lease lapsed (worker died, or lost Redis) is re-driven by the reaper.",
    )
    reaper_interval_s: float = Field(
        default=5.0,
        gt=0,
        le=3600,
        description="Seconds between reaper passes (also run at start-up): due deferred jobs are enqueued, orphaned "
        "jobs re-driven or their tasks failed, episodes of finished or lost tasks deleted.",
    )
    reaper_grace_s: float = Field(
        default=30.0,
        ge=1,
        le=3600,
        description="Seconds a new or re-driven job is left alone by the reaper before it can count as orphaned.",
    )
    max_job_runs: int = Field(
        default=3, ge=1, le=100, description="Starts of one job after which an orphaned run fails its task instead."
    )
    call_retries: int = Field(
        default=3,
        ge=0,
        le=20,
        description="Extra tries of a planner/twin/executor call that finds the service unreachable or answering "
        "503 (backoff from GATEWAY_CALL_BACKOFF_S, doubling, full jitter); then the job is deferred.",
    )
    call_backoff_s: float = Field(default=0.5, gt=0, le=60, description="First backoff between call retries, seconds.")
    defer_max_s: float = Field(
        default=900.0,
        ge=0,
        le=86400,
        description="Seconds a job may keep waiting, re-queued with backoff, for an executor slot (429) or an "
        "unavailable service before it fails with that error (distributed mode).",
    )
    cleanup_episodes: bool = Field(
        default=True, description="Delete the executor episode when a task finishes (frees its simulation)."
    )

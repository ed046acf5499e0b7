"""Settings of the twin service and its Celery workers (environment variables ``TWIN_*``)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AliasChoices, Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from services.common.limits import DEFAULT_MAX_BODY_BYTES

#: Seconds between the soft and the hard time limit of a chunk task (the soft one fires first).
SOFT_LIMIT_MARGIN_S = 10


class TwinSettings(BaseSettings):
    """Twin configuration. Every field can be set as ``TWIN_<NAME>`` (the Redis URL also as ``REDIS_URL``).

    The HTTP service and the Celery workers read the same settings, so both agree on the broker,
    the key prefix and the time limits.
    """

    model_config = SettingsConfigDict(env_prefix="TWIN_", extra="ignore", populate_by_name=True)

    host: str = Field(default="127.0.0.1", description="Interface the HTTP server binds to.")
    port: Annotated[int, Field(ge=1, le=65535)] = Field(default=8002, description="TCP port of the HTTP server.")
    mode: Literal["inline", "celery"] = Field(
        default="inline",
        description="Where candidates are simulated: 'inline' in the HTTP process, or 'celery' fanned out as chunk "
        "tasks over Redis to twin workers (`celery -A services.twin.worker worker -Q twin`).",
    )
    redis_url: str = Field(
        default="redis://127.0.0.1:6379/0",
        validation_alias=AliasChoices("TWIN_REDIS_URL", "REDIS_URL", "redis_url"),
        description="Redis used as Celery broker and result backend, and for the running-task records.",
    )
    key_prefix: str = Field(
        default="adaptpnp",
        pattern=r"^[A-Za-z0-9_.-]{1,64}$",
        description="Prefix of every Redis key the twin writes (Celery's queues and results included), so several "
        "stacks can share one Redis.",
    )
    queue: str = Field(
        default="twin", pattern=r"^[A-Za-z0-9_.-]{1,64}$", description="Celery queue the chunk tasks are sent to."
    )
    task_time_limit_s: Annotated[int, Field(ge=15, le=86400)] = Field(
        default=120,
        description=f"Hard time limit of one chunk task, seconds; the soft limit is {SOFT_LIMIT_MARGIN_S} s less. "
        "Must stay below the visibility timeout so a live task is never redelivered.",
    )
    visibility_timeout_s: Annotated[int, Field(ge=30, le=7 * 86400)] = Field(
        default=3600,
        description="Redis visibility timeout: an unacknowledged chunk task (its worker host died) is redelivered "
        "after this many seconds. A worker process killed under a live worker is redelivered at once.",
    )
    max_tasks_per_child: Annotated[int, Field(ge=1)] = Field(
        default=200, description="Chunk tasks a worker process runs before it is replaced (pybullet leaks memory)."
    )
    max_memory_per_child_kb: Annotated[int, Field(ge=0)] = Field(
        default=0,
        description="Resident memory (KiB) after which a worker process is replaced once its task ends; 0: no limit.",
    )
    gather_timeout_s: Annotated[float, Field(gt=0, le=86400)] = Field(
        default=240.0,
        description="Seconds the HTTP service waits for all chunk tasks of one sampling job before it fails "
        "with code 'timeout'.",
    )
    result_expires_s: Annotated[int, Field(ge=60)] = Field(
        default=3600, description="Seconds chunk results are kept in Redis if nobody collects them."
    )
    readiness_timeout_s: Annotated[float, Field(gt=0, le=30)] = Field(
        default=1.0, description="Seconds /readyz waits for Redis and for a worker to answer a ping (celery mode)."
    )
    world_cache_size: Annotated[int, Field(ge=1, le=64)] = Field(
        default=4, description="Scenes whose pybullet worlds each process keeps alive between requests."
    )
    max_body_bytes: Annotated[int, Field(ge=1024)] = Field(
        default=DEFAULT_MAX_BODY_BYTES, description="Largest request body accepted; bigger ones get 413."
    )

    @model_validator(mode="after")
    def _limits(self) -> TwinSettings:
        if self.visibility_timeout_s <= self.task_time_limit_s:
            raise ValueError(
                f"visibility_timeout_s ({self.visibility_timeout_s}) must exceed task_time_limit_s "
                f"({self.task_time_limit_s}), or Redis redelivers chunk tasks that are still running"
            )
        return self

    @property
    def soft_time_limit_s(self) -> int:
        """Soft time limit of a chunk task, seconds."""
        return self.task_time_limit_s - SOFT_LIMIT_MARGIN_S

    @property
    def running_key_ttl_s(self) -> int:
        """Lifetime of a running-task record: it outlives the hard time limit, then Redis drops it."""
        return self.task_time_limit_s + 30

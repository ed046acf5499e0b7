"""Settings of the executor service (environment variables prefixed ``EXECUTOR_``)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class ExecutorSettings(BaseSettings):
    """Everything the executor service reads from its environment."""

    model_config = SettingsConfigDict(env_prefix="EXECUTOR_", extra="ignore")

    host: str = Field(default="127.0.0.1", description="Interface the HTTP server binds to.")
    port: Annotated[int, Field(ge=1, le=65535)] = Field(default=8003, description="TCP port of the HTTP server.")
    max_episodes: Annotated[int, Field(ge=1, le=256)] = Field(
        default=8,
        description="Live episodes kept at once. Beyond it a create is answered 429 with Retry-After (the gateway "
        "keeps the task queued and retries); only an idle episode whose lease lapsed is evicted to make room.",
    )
    episode_lease_s: Annotated[float, Field(gt=0, le=86400)] = Field(
        default=1800.0,
        description="Seconds an episode stays reserved for its task after its last use (create, observe, step); "
        "after that an idle episode counts as abandoned: it is closed by the periodic sweep or evicted for a new one.",
    )
    sweep_interval_s: Annotated[float, Field(gt=0, le=3600)] = Field(
        default=30.0, description="Seconds between sweeps that close idle episodes whose lease lapsed."
    )
    backend: Literal["sim"] = Field(
        default="sim",
        description="Execution backend: 'sim' (pybullet Franka Panda). A real arm driver plugs in through "
        "services.executor.driver.Driver and registers its own name.",
    )
    record_hz: Annotated[float, Field(ge=0, le=240)] = Field(
        default=10.0,
        description="Samples per simulated second of each step's recorded motion (arm joints and object poses, "
        "returned in the step's feedback; the dashboard and `adaptpnp demo` replay it); 0 records nothing.",
    )

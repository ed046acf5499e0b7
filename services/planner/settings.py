"""Settings of the planner service (environment variables prefixed ``PLANNER_``)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AliasChoices, Field, SecretStr, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


class PlannerSettings(BaseSettings):
    """Everything the planner service reads from its environment.

    The OpenAI API key is read from ``PLANNER_OPENAI_API_KEY`` or, failing that, the usual ``OPENAI_API_KEY``.
    It is never logged nor echoed (a ``SecretStr``).
    """

    model_config = SettingsConfigDict(env_prefix="PLANNER_", extra="ignore", populate_by_name=True)

    backend: Literal["offline", "openai", "oracle"] = Field(
        default="offline",
        description="Planner backend: 'offline' (built-in deterministic rules, no network), 'openai' "
        "(an OpenAI-compatible chat-completions endpoint: OpenAI, vLLM, Ollama, ...) or 'oracle' (the "
        "benchmark tasks' scripted known-correct plans, for measuring the tasks and skills).",
    )
    host: str = Field(default="127.0.0.1", description="Interface the HTTP server binds to.")
    port: Annotated[int, Field(ge=1, le=65535)] = Field(default=8001, description="TCP port of the HTTP server.")
    openai_base_url: str = Field(
        default="https://api.openai.com/v1",
        description="Base URL of the OpenAI-compatible API; requests go to '{base_url}/chat/completions'.",
    )
    openai_model: str = Field(
        default="gpt-4o", min_length=1, description="Model name for planning, reflection and selection."
    )
    openai_api_key: SecretStr | None = Field(
        default=None,
        validation_alias=AliasChoices("PLANNER_OPENAI_API_KEY", "OPENAI_API_KEY"),
        description="API key sent as 'Authorization: Bearer'; also read from OPENAI_API_KEY. "
        "Leave unset for local servers that need none.",
    )
    grounding_model: str | None = Field(
        default=None,
        description="Model name for 2D grounding (pixel localisation); default: the same as openai_model.",
    )
    timeout_s: Annotated[float, Field(gt=0, le=600)] = Field(
        default=30.0,
        description="Timeout of one HTTP request to the VLM endpoint, seconds (read; connect is capped at 10 s). "
        "A read timeout is not retried, so a hanging endpoint costs this long per planner call.",
    )
    budget_s: Annotated[float, Field(gt=0, le=3600)] = Field(
        default=60.0,
        description="Total time budget of one planner task (a plan, reflection, selection or grounding answer) over "
        "all its VLM requests, backoff sleeps and the re-ask after an invalid answer, seconds; then it fails "
        "service_unavailable. The gateway's planner client waits this long plus a margin (read from the same "
        "variable).",
    )
    openai_response_format: Literal["json_schema", "json_object", "text"] = Field(
        default="json_schema",
        description="How the answer format is asked for: 'json_schema' (structured outputs, a named schema per call "
        "kind: OpenAI, vLLM, Ollama >= 0.5, LM Studio), 'json_object' (JSON mode) or 'text' (nothing sent). A "
        "server that rejects it with HTTP 400 gets the next weaker one.",
    )
    openai_strict_schema: bool = Field(
        default=True, description="Send json_schema with strict=true (OpenAI's constrained decoding)."
    )
    max_tokens: Annotated[int, Field(ge=16, le=200000)] | None = Field(
        default=None,
        description="max_tokens sent with each request (unset: the server's default); an answer cut at it is "
        "re-asked once, then an invalid_answer.",
    )
    max_retries: Annotated[int, Field(ge=0, le=10)] = Field(
        default=2, description="Retries after a 429, a 5xx or a transport error, with exponential backoff and jitter."
    )
    temperature: Annotated[float, Field(ge=0.0, le=2.0)] = Field(
        default=0.0, description="Sampling temperature sent to the VLM."
    )

    @model_validator(mode="after")
    def _default_grounding_model(self) -> PlannerSettings:
        if not self.grounding_model:
            self.grounding_model = self.openai_model
        return self

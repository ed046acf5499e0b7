"""The internal service token and the exposure rule, framework-free (the clients and the apps share it).

The planner, twin and executor trust only callers that present ``Authorization: Bearer <token>``
with the token in ``ADAPTPNP_INTERNAL_TOKEN`` (when it is set; with none set they are open, which
is only allowed on loopback). The gateway's clients and the episode workers send it. Tokens are
compared in constant time (:func:`hmac.compare_digest`) and never appear in messages or logs.

No FastAPI here: the route dependency lives in :mod:`services.common.http`, so the HTTP clients
(imported by the services' domain code) can send the header without pulling the web framework in.
"""

from __future__ import annotations

import hmac
import ipaddress
import secrets

from pydantic import AliasChoices, Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict

#: Environment variable holding the service-to-service token.
INTERNAL_TOKEN_ENV = "ADAPTPNP_INTERNAL_TOKEN"

#: Paths every service answers without credentials: liveness, readiness and the API description.
OPEN_PATHS = frozenset({"/healthz", "/readyz", "/metrics", "/openapi.json", "/docs", "/docs/oauth2-redirect", "/redoc"})


class InternalAuthSettings(BaseSettings):
    """The service-to-service token every process of the stack reads (no prefix: one variable for all)."""

    model_config = SettingsConfigDict(extra="ignore", populate_by_name=True)

    internal_token: SecretStr | None = Field(
        default=None,
        validation_alias=AliasChoices(INTERNAL_TOKEN_ENV, "internal_token"),
        description="Shared secret the planner, twin and executor require as `Authorization: Bearer <token>` "
        "and the gateway and its workers send. Unset: the internal services accept any caller, which they allow "
        "only when bound to loopback. `adaptpnp up` generates a random one when unset. Use at least 32 random "
        "characters (`python -c 'import secrets; print(secrets.token_urlsafe(32))'`).",
    )


def internal_token() -> str | None:
    """The token from the environment, or ``None`` when unset or empty."""
    secret = InternalAuthSettings().internal_token
    value = secret.get_secret_value().strip() if secret is not None else ""
    return value or None


def new_token() -> str:
    """A fresh random token (256 bits, URL-safe)."""
    return secrets.token_urlsafe(32)


def bearer_headers(token: str | None) -> dict[str, str]:
    """The ``Authorization`` header carrying ``token`` (empty when there is none)."""
    return {"authorization": f"Bearer {token}"} if token else {}


def parse_bearer(header: str | None) -> str | None:
    """The credential of an ``Authorization: Bearer <credential>`` header, or ``None``."""
    if not header:
        return None
    scheme, _, credential = header.strip().partition(" ")
    credential = credential.strip()
    if scheme.lower() != "bearer" or not credential:
        return None
    return credential


def token_matches(expected: str, presented: str | None) -> bool:
    """Whether ``presented`` is ``expected``, compared in constant time."""
    if presented is None:
        return False
    return hmac.compare_digest(expected.encode(), presented.encode())


def is_loopback(host: str) -> bool:
    """Whether a bind address only accepts connections from this machine (127.0.0.0/8, ::1, localhost)."""
    name = host.strip().strip("[]").lower()
    if name == "localhost":
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False  # a host name or 0.0.0.0-like wildcard: reachable from elsewhere, as far as we know


class ExposureError(RuntimeError):
    """A service would listen beyond loopback without the credentials that protect it."""


def check_exposure(service: str, host: str, *, protected: bool, variable: str) -> None:
    """Refuse to serve ``service`` on a non-loopback ``host`` unless it is ``protected``.

    Raises :class:`ExposureError` naming ``variable``, the setting that would protect it.
    """
    if protected or is_loopback(host):
        return
    raise ExposureError(
        f"refusing to start the {service} on {host}: it would accept requests from other machines without "
        f"authentication; set {variable} (or bind it to 127.0.0.1)"
    )

"""The gateway's API keys, the owner id recorded on tasks, and the per-key limits of ``POST /v1/tasks``.

Keys come from ``GATEWAY_API_KEYS`` (comma-separated) and/or ``GATEWAY_API_KEYS_FILE`` (one
``sha256:<hex>`` per line). Only SHA-256 digests are kept in memory; a presented key is hashed and
compared with every digest in constant time (:func:`hmac.compare_digest`, no early exit). A key's
id, the owner recorded on the tasks it creates, is the first 16 hex digits of its digest: it names
the key in records and logs without revealing it (keys are random, so the digest cannot be reversed).

The limits live in Redis, so every gateway process of a stack shares them: a fixed one-minute window
counter of submissions per key, and a set of each key's tasks that are not finished yet (pruned of
finished ones on every check, so no other code has to remember to decrement it).

Framework-free on purpose: the FastAPI dependency that uses it is in :mod:`services.gateway.app`.
"""

from __future__ import annotations

import hashlib
import hmac
import math
import re
import secrets
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from services.common.auth import parse_bearer
from services.gateway.settings import GatewaySettings

#: Hex digits of a key's SHA-256 digest that form its id.
KEY_ID_CHARS = 16
#: Seconds a client over its concurrent-task bound is told to wait before retrying.
ACTIVE_RETRY_AFTER_S = 5

_DIGEST_LINE = re.compile(r"^(?:sha256:)?([0-9a-fA-F]{64})$")


def key_digest(key: str) -> str:
    """The SHA-256 hex digest of an API key, as key files store it."""
    return hashlib.sha256(key.encode()).hexdigest()


def key_id(digest: str) -> str:
    """The id of the key with this digest: what task records name as their owner."""
    return digest[:KEY_ID_CHARS].lower()


def new_api_key() -> tuple[str, str]:
    """A fresh random API key and its key-file line ``sha256:<hex>``."""
    key = secrets.token_urlsafe(32)
    return key, f"sha256:{key_digest(key)}"


class KeyFileError(ValueError):
    """A key file that cannot be read or has a line that is not a SHA-256 digest."""


def parse_key_file(text: str, source: str = "the key file") -> list[str]:
    """The digests of a key file: one ``sha256:<64 hex digits>`` (or bare digest) per line, ``#`` comments."""
    digests = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        match = _DIGEST_LINE.match(line)
        if match is None:  # the line itself is not quoted: it might be a plaintext key put there by mistake
            raise KeyFileError(
                f"{source} line {number} is not 'sha256:<64 hex digits>'; store keys hashed (`adaptpnp api-key`)"
            )
        digests.append(match.group(1).lower())
    return digests


class Keyring:
    """The accepted API keys, as digests. Empty: the API is open (allowed on loopback only)."""

    def __init__(self, digests: Iterable[str]) -> None:
        self._digests = sorted({d.lower() for d in digests})

    @classmethod
    def from_keys(cls, keys: Iterable[str]) -> Keyring:
        """A keyring of plaintext keys (blank ones ignored)."""
        return cls(key_digest(k.strip()) for k in keys if k.strip())

    @classmethod
    def from_settings(cls, settings: GatewaySettings) -> Keyring:
        """``GATEWAY_API_KEYS`` plus the digests of ``GATEWAY_API_KEYS_FILE``."""
        digests = [key_digest(k.strip()) for k in settings.api_keys.get_secret_value().split(",") if k.strip()]
        if settings.api_keys_file:
            path = Path(settings.api_keys_file)
            try:
                text = path.read_text()
            except OSError as exc:
                raise KeyFileError(
                    f"cannot read GATEWAY_API_KEYS_FILE {path} ({type(exc).__name__}); fix the path or unset it"
                ) from exc
            digests += parse_key_file(text, f"GATEWAY_API_KEYS_FILE {path}")
        return cls(digests)

    @property
    def enabled(self) -> bool:
        """Whether any key is configured (requests then need one)."""
        return bool(self._digests)

    def __len__(self) -> int:
        return len(self._digests)

    def identify(self, presented: str | None) -> str | None:
        """The id of the presented key, or ``None`` when it is not one of ours (constant time in the keys)."""
        if presented is None:
            return None
        digest = key_digest(presented).encode()
        found = None
        for known in self._digests:  # every digest is compared, so the time does not say which one matched
            if hmac.compare_digest(digest, known.encode()):
                found = known
        return key_id(found) if found is not None else None

    def identify_header(self, authorization: str | None) -> str | None:
        """The key id of an ``Authorization: Bearer <key>`` header value, or ``None``."""
        return self.identify(parse_bearer(authorization))


class LimitExceededError(Exception):
    """A key is over its rate limit or its concurrent-task bound; ``retry_after_s`` says when to try again."""

    def __init__(self, message: str, retry_after_s: int) -> None:
        super().__init__(message)
        self.message = message
        self.retry_after_s = max(1, int(retry_after_s))


class TaskQuota:
    """Per-key limits of task submission, kept in Redis under ``{key_prefix}:quota:*``.

    ``rate_per_min`` submissions per fixed minute window and ``max_active`` unfinished tasks per key;
    0 disables either. ``clock`` (seconds) is injectable for tests.
    """

    def __init__(
        self,
        redis: Any,
        key_prefix: str,
        *,
        rate_per_min: int,
        max_active: int,
        active_ttl_s: int = 7 * 24 * 3600,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self.redis = redis
        self.key_prefix = key_prefix
        self.rate_per_min = rate_per_min
        self.max_active = max_active
        self.active_ttl_s = active_ttl_s
        self.clock = clock

    def rate_key(self, owner: str, window: int) -> str:
        """Counter of ``owner``'s submissions in minute ``window``."""
        return f"{self.key_prefix}:quota:rate:{owner}:{window}"

    def active_key(self, owner: str) -> str:
        """Set of ``owner``'s task ids that may still be unfinished."""
        return f"{self.key_prefix}:quota:active:{owner}"

    def check(self, owner: str, is_active: Callable[[str], bool]) -> None:
        """Count one submission by ``owner``; raise :class:`LimitExceededError` when a limit is reached.

        ``is_active(task_id)`` tells whether a task is still queued or running; finished (or expired)
        ones are dropped from the set. The concurrent bound is checked first, so a refused
        submission does not use up the rate.
        """
        if self.max_active > 0:
            key = self.active_key(owner)
            members = [m.decode() if isinstance(m, bytes) else str(m) for m in self.redis.smembers(key)]
            done = [m for m in members if not is_active(m)]
            if done:
                self.redis.srem(key, *done)
            active = len(members) - len(done)
            if active >= self.max_active:
                raise LimitExceededError(
                    f"this API key has {active} unfinished tasks, the most it may have at once "
                    f"(GATEWAY_MAX_ACTIVE_TASKS={self.max_active}); wait for one to finish or cancel one",
                    ACTIVE_RETRY_AFTER_S,
                )
        if self.rate_per_min > 0:
            now = self.clock()
            window = int(now // 60)
            key = self.rate_key(owner, window)
            pipe = self.redis.pipeline()
            pipe.incr(key)
            pipe.expire(key, 120)
            count = int(pipe.execute()[0])
            if count > self.rate_per_min:
                raise LimitExceededError(
                    f"this API key submitted {self.rate_per_min} tasks this minute, its limit "
                    "(GATEWAY_RATE_LIMIT_PER_MIN); retry after the Retry-After seconds",
                    math.ceil((window + 1) * 60 - now),
                )

    def add_active(self, owner: str, task_id: str) -> None:
        """Record a new unfinished task of ``owner``."""
        if self.max_active <= 0:
            return
        key = self.active_key(owner)
        pipe = self.redis.pipeline()
        pipe.sadd(key, task_id)
        pipe.expire(key, self.active_ttl_s)
        pipe.execute()

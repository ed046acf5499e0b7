"""Limits every service shares, as plain constants (no framework import, so settings modules stay light)."""

from __future__ import annotations

#: Default cap on request bodies, bytes (a scene spec with images is far below this).
DEFAULT_MAX_BODY_BYTES = 4 * 1024 * 1024

"""Wire types used by every boundary: poses, images, errors."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from adaptpnp.errors import ErrorCode
from adaptpnp.geometry import quat_normalize

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]


class Contract(BaseModel):
    """Base of every wire model: unknown fields are rejected so typos fail loudly."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True)


class Pose(Contract):
    """A rigid pose in the world frame: position in metres, orientation as a unit quaternion (x, y, z, w).

    A non-unit quaternion is normalised on input; a zero or non-finite one is rejected.
    """

    position: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(
        description="Position (x, y, z) in metres in the world frame."
    )
    orientation: tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat] = Field(
        default=(0.0, 0.0, 0.0, 1.0),
        description="Orientation as a unit quaternion (x, y, z, w); normalised on input, zero rejected.",
    )

    @field_validator("orientation")
    @classmethod
    def _unit_quaternion(cls, q: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        if any(not math.isfinite(v) for v in q):
            raise ValueError("quaternion components must be finite numbers")
        return quat_normalize(q)

    def as_tuple(self) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        """The pose as ``(position, quaternion)`` tuples, the form the geometry helpers take."""
        return tuple(self.position), tuple(self.orientation)  # type: ignore[return-value]


class EncodedImage(Contract):
    """An RGB image carried inline as base64-encoded PNG."""

    media_type: Literal["image/png"] = Field(default="image/png", description="MIME type of the encoded data.")
    width: int = Field(gt=0, le=4096, description="Width in pixels.")
    height: int = Field(gt=0, le=4096, description="Height in pixels.")
    data: str = Field(description="Base64-encoded PNG bytes.")


class DepthImage(Contract):
    """A depth image in metres along the camera's optical axis (z in the OpenCV camera frame)."""

    encoding: Literal["float32-le"] = Field(
        default="float32-le", description="Row-major little-endian float32 values, base64-encoded."
    )
    width: int = Field(gt=0, le=4096, description="Width in pixels.")
    height: int = Field(gt=0, le=4096, description="Height in pixels.")
    data: str = Field(description="Base64-encoded depth values in metres, row-major, height x width.")


class ErrorInfo(Contract):
    """A failure as reported across a boundary: a code from the closed set and a message for people."""

    code: ErrorCode = Field(description="Machine-readable failure code from the closed set.")
    message: str = Field(description="What went wrong and, where possible, what to do about it.")


class Problem(Contract):
    """Body of every 4xx/5xx answer of every service."""

    detail: str = Field(description="What was wrong with the request and what to do about it.")
    code: ErrorCode = Field(default=ErrorCode.invalid_request, description="Failure code from the closed set.")
    errors: list[dict[str, object]] = Field(
        default_factory=list, description="Field-level validation errors, when the body failed validation."
    )

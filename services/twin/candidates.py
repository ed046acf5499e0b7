"""What every candidate generator shares: the seeded stream of each candidate, the resting height of an orientation
(a mesh's from its contact shape) and the heading sampled around."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import ObjectSpec
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import box_corners, heading_of


def resting_offset(obj: ObjectSpec, orientation: Sequence[float]) -> float:
    """Height of the object's centre above its lowest point at an orientation (the same for any heading): a mesh's
    from its contact shape (:func:`adaptpnp.assets.resting_height`), a box's or cylinder's from its box."""
    if obj.mesh is not None:
        from adaptpnp.assets import resting_height

        return resting_height(obj.mesh, orientation)
    corners = box_corners((0.0, 0.0, 0.0), orientation, obj.size)
    return float(-corners[:, 2].min())


def anchor_heading(request: SampleRequest, current: Pose) -> float:
    """The heading sampled around: ``anchor_yaw``, else the object's current heading."""
    return float(request.anchor_yaw) if request.anchor_yaw is not None else heading_of(current.orientation)


def candidate_rng(seed: int, sample_id: int) -> np.random.Generator:
    """The generator of candidate ``sample_id``: seeded by ``(seed, sample_id)`` only."""
    return np.random.default_rng(np.random.SeedSequence([seed % 2**64, sample_id]))

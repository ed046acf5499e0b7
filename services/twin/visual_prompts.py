"""Visual prompts: the current scene rendered once, each candidate drawn over it translucent and numbered.

The scene is rendered with pybullet's TinyRenderer (no GPU, no screen) from the scene's camera,
with the objects at their current poses and the task target drawn as in observations. Each of
the top candidates gets its own image: that image with the candidate's box drawn in
:data:`CANDIDATE_COLOR` at :data:`CANDIDATE_ALPHA` and labelled with its rank (``Candidate.index``), and the
target's outline drawn again over it (a candidate near the target would otherwise hide it).
"""

from __future__ import annotations

import numpy as np

from adaptpnp.camera import encode_png
from adaptpnp.contracts.common import EncodedImage
from adaptpnp.contracts.twin import Candidate, SampleRequest
from adaptpnp.sim.render import draw_target, overlay_ghost, render
from services.twin.scene import current_poses
from services.twin.world_cache import WORLDS, WorldCache

#: Colour of the candidate ghost (magenta: far from the target's green, the region's yellow and the table's wood).
CANDIDATE_COLOR = (225, 50, 225)
#: Opacity of the candidate ghost.
CANDIDATE_ALPHA = 0.45
#: Colour of the target's outline, redrawn over the candidate so a candidate never hides where the target is.
TARGET_OUTLINE_COLOR = (60, 220, 120)


def scene_image(request: SampleRequest, *, cache: WorldCache | None = None) -> np.ndarray:
    """RGB (HxWx3 uint8) of the scene with the objects at their current poses and the target drawn."""
    world = (cache if cache is not None else WORLDS).get(request.scene)
    poses = {name: pose.as_tuple() for name, pose in current_poses(request).items()}
    with world.lock:
        world.place_all(poses)
        rgb, _, _ = render(world.client, request.scene.camera)
    return draw_target(rgb, request.scene)


def candidate_image(request: SampleRequest, base: np.ndarray, candidate: Candidate) -> np.ndarray:
    """``base`` with one candidate drawn translucent and numbered, the target's outline drawn again on top."""
    assert request.step.object is not None
    size = request.scene.object(request.step.object).size
    drawn = overlay_ghost(
        base,
        request.scene.camera,
        candidate.pose.position,
        candidate.pose.orientation,
        size,
        color=CANDIDATE_COLOR,
        alpha=CANDIDATE_ALPHA,
        label=str(candidate.index),
    )
    target = request.scene.target
    if target.pose is None:
        return drawn
    return overlay_ghost(  # outline only (no fill): the target stays visible under an overlapping candidate
        drawn,
        request.scene.camera,
        target.pose.position,
        target.pose.orientation,
        request.scene.object(target.object).size,
        color=TARGET_OUTLINE_COLOR,
        alpha=0.0,
    )


def render_prompts(
    request: SampleRequest, candidates: list[Candidate], *, cache: WorldCache | None = None
) -> list[EncodedImage]:
    """One PNG per candidate, the scene rendered once."""
    base = scene_image(request, cache=cache)
    return [encode_png(candidate_image(request, base, c)) for c in candidates]

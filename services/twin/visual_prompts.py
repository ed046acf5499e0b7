"""Visual prompts: the current scene rendered once, each candidate drawn over it translucent and numbered.

The scene is rendered with pybullet's TinyRenderer (no GPU, no screen) from the scene's camera,
with the objects at their current poses and the task target drawn as in observations. Each of
the top candidates gets its own image: that image with the candidate's box drawn in
:data:`CANDIDATE_COLOR` at :data:`CANDIDATE_ALPHA` and labelled with its rank (``Candidate.index``).
"""

from __future__ import annotations

import numpy as np

from adaptpnp.camera import encode_png
from adaptpnp.contracts.common import EncodedImage
from adaptpnp.contracts.twin import Candidate, SampleRequest
from adaptpnp.sim.render import draw_target, overlay_ghost, render
from services.twin.scene import current_poses
from services.twin.world_cache import WORLDS, WorldCache

#: Colour of the candidate ghost (cyan: distinct from the target's green and the table's wood).
CANDIDATE_COLOR = (40, 200, 255)
#: Opacity of the candidate ghost.
CANDIDATE_ALPHA = 0.45


def scene_image(request: SampleRequest, *, cache: WorldCache | None = None) -> np.ndarray:
    """RGB (HxWx3 uint8) of the scene with the objects at their current poses and the target drawn."""
    world = (cache if cache is not None else WORLDS).get(request.scene)
    poses = {name: pose.as_tuple() for name, pose in current_poses(request).items()}
    with world.lock:
        world.place_all(poses)
        rgb, _, _ = render(world.client, request.scene.camera)
    return draw_target(rgb, request.scene)


def candidate_image(request: SampleRequest, base: np.ndarray, candidate: Candidate) -> np.ndarray:
    """``base`` with one candidate drawn translucent and numbered."""
    assert request.step.object is not None
    size = request.scene.object(request.step.object).size
    return overlay_ghost(
        base,
        request.scene.camera,
        candidate.pose.position,
        candidate.pose.orientation,
        size,
        color=CANDIDATE_COLOR,
        alpha=CANDIDATE_ALPHA,
        label=str(candidate.index),
    )


def render_prompts(
    request: SampleRequest, candidates: list[Candidate], *, cache: WorldCache | None = None
) -> list[EncodedImage]:
    """One PNG per candidate, the scene rendered once."""
    base = scene_image(request, cache=cache)
    return [encode_png(candidate_image(request, base, c)) for c in candidates]

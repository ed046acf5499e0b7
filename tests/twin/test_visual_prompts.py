"""Visual prompts are real renders of the scene with each candidate drawn where its pose projects."""

from __future__ import annotations

import numpy as np
from twin_factories import push_request

from adaptpnp.camera import decode_png, project
from adaptpnp.geometry import box_corners
from services.twin.pipeline import sample
from services.twin.visual_prompts import CANDIDATE_ALPHA, CANDIDATE_COLOR, scene_image


def test_prompts_are_renders_with_the_candidate_where_it_projects() -> None:
    req = push_request(render=True, position_radius_m=0.03, yaw_range_rad=0.5, top_k=4)
    result = sample(req)
    assert len(result.candidates) == 4
    base = scene_image(req).astype(float)
    k = req.scene.camera.intrinsics
    box = req.scene.object("box")
    images = []
    for cand in result.candidates:
        assert cand.image is not None
        assert (cand.image.width, cand.image.height) == (k.width, k.height)
        rgb = decode_png(cand.image)
        images.append(rgb)
        assert rgb.shape == (k.height, k.width, 3)
        assert rgb.std() > 10 and len(np.unique(rgb.reshape(-1, 3), axis=0)) >= 8  # not blank
        # points inside the candidate's projected footprint, away from the number label at its centre
        corners = box_corners(cand.pose.position, cand.pose.orientation, box.size)
        uv = project(corners, req.scene.camera)[:, :2]
        centre = uv.mean(axis=0)
        blended = 0
        for corner in uv:
            u, v = np.rint(centre + 0.7 * (corner - centre)).astype(int)
            expected = (1 - CANDIDATE_ALPHA) * base[v, u] + CANDIDATE_ALPHA * np.asarray(CANDIDATE_COLOR, dtype=float)
            if np.abs(rgb[v, u].astype(float) - expected).max() <= 3:
                blended += 1
        assert blended >= 6, f"candidate {cand.index}: only {blended} of 8 probes show the ghost colour"
        # far from the candidate the prompt is the scene render itself
        far = np.abs(rgb[5:25, 5:25].astype(float) - base[5:25, 5:25]).max()
        assert far == 0
    # the box as it stands now is in the picture: its colour appears where its current pose projects
    cu, cv, _ = project([req.scene.object("box").pose.position], req.scene.camera)[0]
    r, _, b = base[round(cv), round(cu)]
    assert r > 150 and b < 100
    assert any(np.any(images[0] != other) for other in images[1:])  # different candidates, different prompts

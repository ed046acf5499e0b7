"""Replaying a recorded episode: the arm and the objects posed frame by frame and drawn to an animated GIF.

The executor records each step's motion (:class:`~adaptpnp.contracts.execution.MotionRecording`: joint
angles and object poses at a modest rate). :func:`render_replay` rebuilds the scene in a private pybullet
DIRECT client with a Panda at the robot's base, sets the recorded joints and poses for each frame (no
physics is stepped: it is a replay, not a re-simulation), renders with the TinyRenderer through the
scene's camera, writes the step's label in a corner and saves an animated GIF (every browser shows it; an
MP4 would need ffmpeg). Frames are subsampled evenly to at most ``max_frames``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pybullet as p
from PIL import Image, ImageDraw

from adaptpnp.contracts.execution import MotionRecording
from adaptpnp.contracts.scene import CameraSpec, SceneSpec
from adaptpnp.panda import load_panda
from adaptpnp.sim.render import render
from adaptpnp.sim.world import World


@dataclass
class ReplayStep:
    """One step's recording and the caption drawn over its frames."""

    label: str
    motion: MotionRecording


def _frames(steps: Sequence[ReplayStep], max_frames: int) -> list[tuple[int, int]]:
    """(step index, frame index) of every frame to draw, evenly subsampled to at most ``max_frames``."""
    all_frames = [(i, j) for i, s in enumerate(steps) for j in range(len(s.motion.frames))]
    if len(all_frames) <= max_frames:
        return all_frames
    stride = len(all_frames) / max_frames
    return [all_frames[int(k * stride)] for k in range(max_frames)]


#: Widest replay frame, pixels: a wider scene camera is scaled down to it (same view, fewer pixels), which keeps
#: a GIF of a few hundred frames to a few MB and seconds of drawing.
REPLAY_MAX_WIDTH = 320


def scaled_camera(camera: CameraSpec, max_width: int) -> CameraSpec:
    """The same camera with its image scaled down to at most ``max_width`` pixels wide (the view unchanged)."""
    k = camera.intrinsics
    if k.width <= max_width:
        return camera
    f = max_width / k.width
    small = k.model_copy(
        update={
            "width": max_width,
            "height": max(1, round(k.height * f)),
            "fx": k.fx * f,
            "fy": k.fy * f,
            "cx": (k.cx + 0.5) * f - 0.5,
            "cy": (k.cy + 0.5) * f - 0.5,
        }
    )
    return camera.model_copy(update={"intrinsics": small})


def render_replay(
    spec: SceneSpec, steps: Sequence[ReplayStep], out: str | Path, *, fps: float = 10.0, max_frames: int = 300
) -> int:
    """Write the animated GIF of ``steps`` to ``out`` through the scene camera (at most :data:`REPLAY_MAX_WIDTH`
    pixels wide); returns the number of frames drawn.

    Raises ``ValueError`` when there is nothing to draw.
    """
    camera = scaled_camera(spec.camera, REPLAY_MAX_WIDTH)
    picks = _frames(steps, max_frames)
    if not picks:
        raise ValueError("the recording has no frames (was EXECUTOR_RECORD_HZ 0, or did no step run?)")
    images: list[Image.Image] = []
    with World(spec) as world:
        base = spec.robot.base_pose
        robot = load_panda(world.client, base.position, base.orientation)
        for i, j in picks:
            step = steps[i]
            frame = step.motion.frames[j]
            for joint, value in zip(step.motion.joint_indices, frame.joints, strict=False):
                p.resetJointState(robot, joint, value, physicsClientId=world.client)
            for name, pose in frame.objects.items():
                if name in world.body_ids and len(pose) == 7:
                    p.resetBasePositionAndOrientation(
                        world.body_ids[name], pose[:3], pose[3:], physicsClientId=world.client
                    )
            rgb, _, _ = render(world.client, camera)
            image = Image.fromarray(rgb)
            draw = ImageDraw.Draw(image)
            caption = f"step {i + 1}/{len(steps)}: {step.label}  t={frame.t:.1f}s"
            draw.rectangle((0, 0, image.width, 14), fill=(0, 0, 0))
            draw.text((4, 2), caption, fill=(255, 255, 255))
            images.append(image.convert("P", palette=Image.Palette.ADAPTIVE, colors=128))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(
        out, save_all=True, append_images=images[1:], duration=max(20, int(1000 / fps)), loop=0, optimize=False
    )
    return len(images)

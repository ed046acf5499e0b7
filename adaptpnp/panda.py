"""The Franka Panda's gripper geometry and the motion error, shared by the executor (which drives the arm)
and the twin (which checks, with no arm, whether the next skill's grasp fits a candidate pose).
"""

from __future__ import annotations

from adaptpnp.contracts.common import ErrorCode

#: Widest total opening of the gripper, metres (each finger travels 4 cm).
MAX_APERTURE_M = 0.08
#: Half extents of one finger as a box in the tool-centre-point frame (x across, y along closing, z along
#: the approach), and the z of its centre: the pads run from 4.3 cm behind the TCP to the tips 1.15 cm ahead.
FINGER_HALF_EXTENTS_M = (0.011, 0.009, 0.02725)
FINGER_CENTER_Z_M = -0.01575


class MotionError(Exception):
    """A motion could not be planned or executed; carries a closed-set code and a human message."""

    def __init__(self, code: ErrorCode, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message


__all__ = ["FINGER_CENTER_Z_M", "FINGER_HALF_EXTENTS_M", "MAX_APERTURE_M", "MotionError"]

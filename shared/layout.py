"""Leg, joint and propeller order: defined here once, used everywhere.

Leg order is FL, FR, RL, RR. Joint order per leg is hip_frontal (abduction, about body x),
hip_sagittal (about the leg's lateral axis), knee. Flat 12-vectors are leg-major:
index = 3 * leg + joint. Per-leg 3-vectors (foot positions, forces) are flattened the same way.
"""

from __future__ import annotations

from typing import Final

LEGS: Final = ("FL", "FR", "RL", "RR")
JOINTS_PER_LEG: Final = ("hip_frontal", "hip_sagittal", "knee")
N_LEGS: Final = len(LEGS)
N_JOINTS: Final = N_LEGS * len(JOINTS_PER_LEG)
N_PROPS: Final = N_LEGS

#: +1 for left legs (positive body y), -1 for right legs.
LEG_SIDE: Final = (1.0, -1.0, 1.0, -1.0)
#: +1 for front legs (positive body x), -1 for rear legs.
LEG_FRONT: Final = (1.0, 1.0, -1.0, -1.0)


def joint_name(leg: str, joint: str) -> str:
    """URDF joint name, e.g. ``FL_hip_frontal``."""
    return f"{leg}_{joint}"


JOINT_NAMES: Final = tuple(joint_name(leg, j) for leg in LEGS for j in JOINTS_PER_LEG)
FOOT_LINKS: Final = tuple(f"{leg}_foot" for leg in LEGS)
PROP_LINKS: Final = tuple(f"{leg}_prop" for leg in LEGS)
BASE_LINK: Final = "base"


def joint_index(leg: int, joint: int) -> int:
    """Index into a flat 12-vector for leg ``leg`` and joint ``joint``."""
    return 3 * leg + joint

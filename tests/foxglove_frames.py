"""Chaining the transforms of a ``foxglove.FrameTransforms`` message, for the frame tests."""

from __future__ import annotations

from typing import Any

import numpy as np

from shared.layout import BASE_LINK
from shared.rotations import quat_to_matrix


def pose(transform: dict[str, Any]) -> np.ndarray:
    """(4, 4) homogeneous matrix of one transform: child frame -> parent frame."""
    r, t = transform["rotation"], transform["translation"]
    out = np.eye(4)
    out[:3, :3] = quat_to_matrix((r["x"], r["y"], r["z"], r["w"]))
    out[:3, 3] = (t["x"], t["y"], t["z"])
    return out


def in_base(message: dict[str, Any], frame: str) -> np.ndarray:
    """(4, 4) pose of ``frame`` in ``base``, chained through the message's parent links."""
    edges = {t["child_frame_id"]: t for t in message["transforms"]}
    out = np.eye(4)
    while frame != BASE_LINK:
        edge = edges[frame]
        out = pose(edge) @ out
        frame = edge["parent_frame_id"]
    return out

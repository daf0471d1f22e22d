"""Which subnetwork serves which leg, and which legs are mirrored (torch-free, numpy only).

Shared by the torch network (training) and the numpy port (inference), so both group legs the
same way. Legs are FL, FR, RL, RR; every sharing mode keeps the legs of one subnet contiguous,
so a (4, ...) array reshapes to (n_subnets, legs_per_subnet, ...) without copying.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.config.crd import Sharing
from shared.features import FORCE_MIRROR_SIGNS, MIRROR_SIGNS, N_FEATURES
from shared.layout import LEG_SIDE, N_LEGS

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class SharingLayout:
    """How the four legs map onto subnetworks.

    Attributes:
        n_subnets: number of distinct weight sets S.
        legs_per_subnet: L = 4 / S.
        mirrored: per leg, whether its features are mirrored (right legs, when sharing).
    """

    n_subnets: int
    legs_per_subnet: int
    mirrored: tuple[bool, ...]

    def input_signs(self) -> FloatArray:
        """(4, N_FEATURES) multiplier applied to raw features before a leg's subnet sees them."""
        out = np.ones((N_LEGS, N_FEATURES))
        for leg, m in enumerate(self.mirrored):
            if m:
                out[leg] = MIRROR_SIGNS
        return out

    def force_signs(self) -> FloatArray:
        """(4, 3) multiplier mapping a subnet's force output back to the leg's body frame."""
        out = np.ones((N_LEGS, 3))
        for leg, m in enumerate(self.mirrored):
            if m:
                out[leg] = FORCE_MIRROR_SIGNS
        return out

    def subnet_of(self, leg: int) -> int:
        """Index of the subnet that serves ``leg``."""
        return leg // self.legs_per_subnet


def sharing_layout(sharing: Sharing) -> SharingLayout:
    """The layout for a sharing mode (see :class:`shared.config.crd.CrdNetConfig`)."""
    right = tuple(side < 0 for side in LEG_SIDE)
    if sharing == "mirror":  # front subnet (FL, FR), rear subnet (RL, RR)
        return SharingLayout(2, 2, right)
    if sharing == "shared":
        return SharingLayout(1, 4, right)
    if sharing == "separate":
        return SharingLayout(4, 1, (False,) * N_LEGS)
    raise ValueError(f"unknown sharing mode {sharing!r}")

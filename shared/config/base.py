"""The base of every config struct: frozen, keyword-only, unknown fields rejected."""

from __future__ import annotations

from typing import Literal

import msgspec

# Which feet a support thrust model stands on. "all_down": every foot, the only choice on the
# robot (Husky-β has no contact sensors; RobotState.foot_contact is the sim's ground truth and
# None on hardware). "ground_truth": the sim's contacts, a sensor the robot does not have.
ContactSource = Literal["all_down", "ground_truth"]


class Config(msgspec.Struct, frozen=True, kw_only=True, forbid_unknown_fields=True):
    """Frozen typed configuration loaded from YAML (see shared.config.loader)."""

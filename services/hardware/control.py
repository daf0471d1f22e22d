"""Arm / disarm: the hardware plant's control message (for the lead to move into shared/).

``ARM`` is a queryable at ``thrustwalk/{robot}/control/arm``: an :class:`ArmRequest` gets an
:class:`ArmReply` saying whether the plant is armed afterwards and, if not, why. Arming is a
request with an answer (never fire-and-forget), so it is not a topic. Disarming is also
possible through ``control/estop`` (engaged disarms).
"""

from __future__ import annotations

from shared.messages import Msg
from shared.topics import ROOT, Service


class ArmRequest(Msg, frozen=True, kw_only=True):
    """Arm (thrust allowed) or disarm (thrust zero) the thrusters."""

    arm: bool
    reason: str = ""  # who and why, for the log


class ArmReply(Msg, frozen=True, kw_only=True):
    """The plant's answer: armed afterwards or not, and why not."""

    accepted: bool
    armed: bool
    reason: str = ""


ARM = Service(f"{ROOT}/{{robot}}/control/arm", ArmRequest, ArmReply)

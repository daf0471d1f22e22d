"""``--dry-run`` end to end: the hardware service reads the devices and writes nothing to them."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from shared.launcher import wait_until
from shared.messages import ArmRequest
from shared.topics import ARM
from tests.integration.test_hardware_service import STAND, Rig

pytestmark = pytest.mark.integration


def test_dry_run_publishes_real_readings_and_writes_nothing(
    router_endpoint: str, tmp_path: Path
) -> None:
    rig = Rig(router_endpoint, tmp_path, "hardware.dry_run=true")
    try:
        assert rig.wait_up(), rig.log()
        rig.thrust_n = 8.0
        reply = rig.bus.request(ARM, ArmRequest(arm=True, reason="dry"), 3.0)
        assert reply.armed and "dry run" in reply.reason
        time.sleep(1.0)
        assert wait_until(lambda: rig.status()[0] == "degraded", 5.0)
        assert rig.status()[1].startswith("dry run")
        state = rig.latest()
        assert state.joint_pos_rad == pytest.approx(STAND, abs=0.003)
        assert state.base_rpy_rad == pytest.approx((0.1, -0.05, 0.0), abs=1e-4)
        extra = rig.health["hardware"].extra
        assert extra["servo.suppressed_writes"] > 0 and extra["fc.suppressed"] > 0
        assert extra["esc0_pwm_us"] > 1000  # what the ESCs would get
        counts = json.loads(rig.inject("counts"))
        (bus,) = counts["buses"]
        assert bus.get("inst_0x82", 0) > 100  # sync reads: yes
        writes = {k: v for k, v in bus.items() if k in ("inst_0x03", "inst_0x83", "inst_0x08")}
        assert writes == {}  # WRITE, SYNC WRITE, REBOOT: never
        assert counts["fc"] == {}  # not one MAVLink message reached the flight controller
        assert rig.events() == []  # no torque, arming or output change
    finally:
        rig.close()

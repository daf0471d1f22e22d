"""A forced fall through the sim service's own step path: a 60 N push on the trotting robot
with the legs alone (``mpc.mode=none``) on the wall-clock plant. The fall is declared on the
state that first holds the fall criterion for ``hold_s``; from the very next tick the thrust
command is 0 and the joints are held, Health says ``fault`` with the reason, commands are
refused, nothing moves until the reset, and the reset clears it."""

from __future__ import annotations

import numpy as np

from services.gait.service import build_loop as build_gait
from services.sim.service import SimService
from shared.config import load_stack
from shared.messages import Push, ResetRequest, RobotState
from shared.runtime import HealthReporter
from tests.fuzz.harness import build


def test_a_60n_push_with_the_legs_alone_faults_and_holds_until_reset() -> None:
    cfg = load_stack(["mpc.mode=none", "lockstep.enabled=false"])
    sim, _, ctx = build("sim", cfg, SimService)
    assert isinstance(sim, SimService)
    gait = build_gait(cfg)
    states: list[RobotState] = []
    fired = -1
    try:
        state = sim.plant.state
        for k in range(2000):
            if k == 500:
                assert sim._on_push_request(Push(force_world_n=(0.0, 60.0, 0.0), duration_s=0.5))
            sim._on_joints(gait.on_state(state).joints)
            state = sim._step()
            states.append(state)
            if fired < 0 and sim.inbox.fault_reason:
                fired = k
                assert not state.estop  # declared on this state: the next step is the first
                health = HealthReporter(ctx, sim).snapshot()
        assert fired > 500, "the push did not knock the robot over"
        assert health.status == "fault" and "fall at t=" in health.detail
        assert health.extra["fault"] == 1.0
        after = states[fired + 1 :]
        assert all(s.estop for s in after)  # thrust 0 at once from the next tick
        assert all(s.thrust_cmd_age_ticks == -1 for s in after)
        assert sim._selection is not None and sim._selection.fault
        np.testing.assert_array_equal(sim._selection.prop_speed_rad_s, 0.0)
        assert ctx.bus.drops.snapshot()["cmd/joints:fault"] > 1000  # the gait is refused
        # the held pose: the joints settle where they were, then nothing moves (the push is
        # over and the robot lies still), until the reset
        last = states[-200:]
        q = np.array([s.joint_pos_rad for s in last])
        base = np.array([s.base_pos_m for s in last])
        assert np.abs(q - q[0]).max() < 1e-3 and np.abs(base - base[0]).max() < 1e-3
        reply = sim._on_reset(ResetRequest(seed=0))
        assert reply.ok and sim.inbox.fault_reason == ""
        assert HealthReporter(ctx, sim).snapshot().status == "ok"
        sim._on_joints(gait.on_state(sim.plant.state).joints)
        assert not sim._step().estop
    finally:
        sim.close()

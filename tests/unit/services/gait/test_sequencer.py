"""The gait state machine (services/gait/sequencer.py), on sim time alone."""

from __future__ import annotations

import numpy as np
import pytest

from services.gait.command import Command
from services.gait.sequencer import Sequencer
from shared.config import load_stack

CFG = load_stack().gait
DT = 0.002


def test_walk_starts_after_the_delay_and_unloads_the_first_swing_legs() -> None:
    seq = Sequencer(CFG)
    seq.request(Command("trot", 0.3))
    t = 0.0
    while seq.clock is None:
        seq.advance(t)
        if seq.clock is None:
            target = seq.load_target(t)
            if t < CFG.start_delay_s - CFG.load_ramp_s - 1e-6:
                np.testing.assert_array_equal(target, 1.0)
            else:  # preload: FR and RL (offset 0.5) lift first
                np.testing.assert_array_equal(target, [1.0, 0.0, 0.0, 1.0])
        t += DT
    assert t - DT == pytest.approx(CFG.start_delay_s, abs=DT)
    assert seq.gait_name == "trot"
    np.testing.assert_allclose(seq.velocity_target(), [0.3, 0.0, 0.0])


def test_velocity_target_is_clamped_to_the_gait() -> None:
    seq = Sequencer(CFG)
    seq.request(Command("cat", 9.0, -9.0, 9.0))
    for k in range(400):
        seq.advance(k * DT)
    cat = CFG.gaits["cat"]
    lim = cat.max_speed_m_s
    np.testing.assert_allclose(seq.velocity_target(), [lim, -lim, cat.max_yaw_rate_rad_s])


def test_stop_keeps_stepping_until_a_still_cycle_then_stands() -> None:
    seq = Sequencer(CFG)
    seq.request(Command("trot", 0.3))
    t = 0.0
    for _ in range(500):
        seq.advance(t)
        t += DT
    seq.request(Command())
    moving_until = t + 0.4  # the ramp takes time to reach zero
    names: list[str] = []
    while seq.clock is not None and t < 5.0:
        seq.advance(t)
        seq.note_velocity(is_zero=t >= moving_until)
        names.append(seq.gait_name)
        t += DT
    assert seq.clock is None and seq.gait_name == "stand"
    assert names.count("trot") > 0  # reported as trot while still stepping
    period = 1.0 / CFG.gaits["trot"].frequency_hz
    assert t >= moving_until + period  # a whole cycle at zero velocity first

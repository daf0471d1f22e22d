"""MpcLoop: due ticks, answer-once, lockstep CRD matching in either order, realtime age
fallback, modes, e-stop, resets and diagnostics, without a bus."""

from __future__ import annotations

from functools import cache

import msgspec
import numpy as np

from services.mpc.loop import Reply
from services.mpc.service import build_loop
from shared.config import StackConfig, load_stack
from shared.config.robot import load_robot_params
from shared.messages import CrdPrediction, MpcDiagnostics, RobotState, ThrustCommand
from thrustwalk.benchmarks.sample import sample_state

LEFT_DOWN_ROLL = -0.05


@cache
def stand_angles() -> tuple[float, ...]:
    cfg = load_stack()
    return load_robot_params(cfg.path(cfg.robot_model)).stand.joint_angles_rad


def cfg_for(mode: str, lockstep: bool = True) -> StackConfig:
    return load_stack([f"mpc.mode={mode}", f"lockstep.enabled={str(lockstep).lower()}"])


def state(tick: int, roll: float = LEFT_DOWN_ROLL, estop: bool = False) -> RobotState:
    return msgspec.structs.replace(
        sample_state(tick),
        base_rpy_rad=(roll, 0.0, 0.1),
        joint_pos_rad=stand_angles(),
        estop=estop,
    )


def crd(tick: int, residual: tuple[float, float, float] = (-5.0, 0.0, 0.0)) -> CrdPrediction:
    return CrdPrediction(tick=tick, force_body_n=(0.0, 0.0, 16.0) * 4,
                         contact_prob=(1.0,) * 4, residual_ang_acc_rad_s2=residual,
                         model_id="test", infer_us=1.0)  # fmt: skip


def one(replies: list[Reply]) -> tuple[ThrustCommand, MpcDiagnostics]:
    assert len(replies) == 1, replies
    return replies[0].thrust, replies[0].diagnostics


def roundtrip(reply: Reply) -> None:
    """What goes on the wire decodes again (ranges, lengths, finiteness)."""
    for msg in (reply.thrust, reply.diagnostics):
        msgspec.json.decode(msgspec.json.encode(msg), type=type(msg))


def test_nominal_answers_due_ticks_once() -> None:
    loop = build_loop(cfg_for("nominal"))
    assert loop.on_state(state(1), 0.0) == []  # not due (every 5 control ticks)
    thrust, diag = one(r := loop.on_state(state(5), 0.0))
    roundtrip(r[0])
    assert thrust.tick == diag.tick == 5
    assert diag.mode_used == "nominal" and diag.status == "solved" and diag.fallback_reason == ""
    h = loop.cfg.mpc.horizon_steps
    assert len(diag.pred_roll_rad) == len(diag.pred_pitch_rad) == len(diag.pred_yaw_rad) == h
    assert max(thrust.thrust_n) > 0.0 and diag.thrust_n == thrust.thrust_n
    assert diag.residual_age_ticks == -1 and diag.residual_ang_acc_rad_s2 == (0.0, 0.0, 0.0)
    solves = loop.counts["solves"]
    again = one(loop.on_state(state(5), 0.0))  # the plant's resend: same reply, no new solve
    assert again[0] == thrust and loop.counts["solves"] == solves


def test_none_mode_publishes_zero_thrust() -> None:
    loop = build_loop(cfg_for("none"))
    thrust, diag = one(loop.on_state(state(0), 0.0))
    assert thrust.thrust_n == (0.0,) * 4 and diag.status == "skipped"
    assert diag.mode_used == "none" and diag.pred_roll_rad == ()


def test_lockstep_crd_waits_for_the_same_tick_in_either_order() -> None:
    loop = build_loop(cfg_for("crd"))
    assert loop.on_state(state(0), 0.0) == []  # state first: wait for crd(0)
    assert loop.on_crd(crd(5)) == []  # a later prediction is kept for its own tick
    _, diag = one(loop.on_crd(crd(0)))
    assert diag.tick == 0 and diag.mode_used == "crd" and diag.residual_age_ticks == 0
    assert diag.residual_ang_acc_rad_s2 == (-5.0, 0.0, 0.0)
    _, diag = one(loop.on_state(state(5), 0.1))  # crd first: answered at once
    assert diag.tick == 5 and diag.mode_used == "crd"


def test_lockstep_crd_gives_up_after_the_wait_limit() -> None:
    loop = build_loop(cfg_for("crd"))
    assert loop.on_state(state(10), 100.0) == []
    assert loop.expire(100.0 + loop.cfg.mpc.crd.lockstep_wait_s / 2) == []
    _, diag = one(loop.expire(100.0 + 2 * loop.cfg.mpc.crd.lockstep_wait_s))
    assert diag.mode_requested == "crd" and diag.mode_used == "nominal"
    assert "no crd prediction for tick 10" in diag.fallback_reason
    assert loop.on_crd(crd(10)) == []  # too late: dropped, the tick was answered


def test_realtime_crd_uses_the_latest_and_falls_back_when_stale() -> None:
    loop = build_loop(cfg_for("crd", lockstep=False))
    _, diag = one(loop.on_state(state(0), 0.0))
    assert diag.mode_used == "nominal" and diag.fallback_reason == "no crd prediction yet"
    loop.on_crd(crd(0))
    _, diag = one(loop.on_state(state(5), 0.0))
    assert diag.mode_used == "crd" and diag.residual_age_ticks == 5
    max_age = loop.cfg.mpc.crd.max_age_ticks
    _, diag = one(loop.on_state(state(5 * (max_age // 5 + 1) + 5), 0.0))
    assert diag.mode_used == "nominal" and "ticks old" in diag.fallback_reason
    assert diag.residual_age_ticks > max_age
    loop.on_crd(crd(100, residual=(1e6, 0.0, 0.0)))
    _, diag = one(loop.on_state(state(100), 0.0))
    assert diag.mode_used == "nominal" and "rad/s²" in diag.fallback_reason
    assert loop.health()["fallbacks"] == 3.0


def test_mode_switch_and_estop() -> None:
    loop = build_loop(cfg_for("crd"))
    assert loop.on_state(state(0), 0.0) == []
    _, diag = one(loop.on_mode("nominal"))  # the waiting state is answered in the new mode
    assert diag.tick == 0 and diag.mode_used == "nominal"
    thrust, diag = one(loop.on_state(state(5, estop=True), 0.0))
    assert thrust.thrust_n == (0.0,) * 4 and diag.status == "estop"
    loop.on_estop(True)
    thrust, diag = one(loop.on_state(state(10), 0.0))
    assert thrust.thrust_n == (0.0,) * 4 and diag.status == "estop"
    loop.on_estop(False)
    thrust, _ = one(loop.on_state(state(15), 0.0))
    assert max(thrust.thrust_n) > 0.0


def crd_thrust(overrides: list[str]) -> tuple[float, ...]:
    """The crd mode's first answer to a left-down roll with a zero residual (so: M alone)."""
    loop = build_loop(load_stack(["mpc.mode=crd", "lockstep.enabled=true", *overrides]))
    loop.on_state(state(0), 0.0)
    thrust, diag = one(loop.on_crd(crd(0, residual=(0.0, 0.0, 0.0))))
    assert diag.mode_used == "crd"
    return thrust.thrust_n


def test_crd_mode_solves_with_its_own_thrust_weight() -> None:
    nominal, _ = one(build_loop(cfg_for("nominal")).on_state(state(0), 0.0))
    assert max(nominal.thrust_n) > 1.0
    # unset: the crd mode solves nominal's problem (with a zero residual, the same thrust)
    assert np.allclose(crd_thrust(["mpc.crd.thrust_weight=null"]), nominal.thrust_n, atol=1e-6)
    heavier = crd_thrust(["mpc.crd.thrust_weight=0.03"])  # 10x nominal's R
    assert sum(heavier) < 0.8 * sum(nominal.thrust_n)
    loop = build_loop(load_stack(["mpc.mode=crd", "mpc.crd.thrust_weight=0.03"]))
    assert loop.mpcs["crd"].model.r == 0.03 and loop.mpcs["nominal"].model.r == 0.003
    assert loop.mpc is loop.mpcs["crd"]
    loop.on_mode("nominal")
    assert loop.mpc is loop.mpcs["nominal"]
    # no weights of its own: one MPC, one warm start
    shared = build_loop(load_stack(["mpc.mode=crd", "mpc.crd.thrust_weight=null"]))
    assert shared.mpcs["crd"] is shared.mpcs["nominal"]


def test_plant_reset_restarts_ticks() -> None:
    loop = build_loop(cfg_for("nominal"))
    one(loop.on_state(state(50), 0.0))
    thrust, _ = one(loop.on_state(state(0), 0.0))
    assert thrust.tick == 0 and loop.counts["resets"] == 1


def test_solver_failure_publishes_zero_thrust_and_a_diagnostic() -> None:
    loop = build_loop(
        load_stack(["mpc.solver.max_iter=1", "mpc.solver.check_termination=1",
                    "mpc.solver.refine=false"])
    )  # fmt: skip
    thrust, diag = one(r := loop.on_state(state(0, roll=-0.4), 0.0))
    roundtrip(r[0])
    assert thrust.thrust_n == (0.0,) * 4 and diag.status != "solved"
    assert diag.pred_roll_rad == () and loop.health()["failures"] == 1.0


def test_support_model_fires_the_right_props_for_a_left_roll_on_the_ground() -> None:
    """The default nominal model (pinned at the feet in contact): roll < 0 -> the right props.

    Without the lateral velocity state both right props fire and the left ones not at all;
    with it (the default) the MPC still rolls the body back, with less net sideways thrust.
    """
    sideways = {}
    for q_v in (0.0, None):
        extra = [] if q_v is None else [f"mpc.weights.lateral_velocity={q_v}"]
        loop = build_loop(load_stack(["mpc.mode=nominal", "lockstep.enabled=true", *extra]))
        s = state(0)
        thrust, _ = one(loop.on_state(s, 0.0))
        f = np.asarray(thrust.thrust_n)
        assert float(loop.acc_per_thrust(s, "nominal")[0] @ f) > 1.0  # rolls it back
        assert f[[1, 3]].sum() > 3.0 * f[[0, 2]].sum()
        lateral = loop.thrust_models["nominal"].lateral_acc_per_thrust(
            np.asarray(s.joint_pos_rad, dtype=np.float64)
        )
        sideways[q_v] = abs(float(lateral @ f))
        if q_v == 0.0:
            assert f[[1, 3]].min() > 1.0 and f[[0, 2]].max() < 1e-3
    assert sideways[None] < 0.8 * sideways[0.0]

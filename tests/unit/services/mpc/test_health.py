"""The mpc service's health: degraded while crd is requested and the MPC runs nominal."""

from __future__ import annotations

from services.mpc.service import build_loop, loop_status
from tests.unit.services.mpc.test_loop import cfg_for, crd, one, state


def test_crd_requested_but_running_nominal_is_degraded() -> None:
    loop = build_loop(cfg_for("crd", lockstep=False))
    assert loop_status(loop) == ("ok", "")  # nothing answered yet
    _, diag = one(loop.on_state(state(0), 0.0))
    assert diag.mode_used == "nominal"
    status, detail = loop_status(loop)
    assert status == "degraded"
    assert "crd requested, running nominal" in detail and "no crd prediction yet" in detail
    loop.on_crd(crd(0))
    _, diag = one(loop.on_state(state(5), 0.0))
    assert diag.mode_used == "crd"
    assert loop_status(loop) == ("ok", "")


def test_nominal_and_none_by_request_are_ok() -> None:
    for mode in ("nominal", "none"):
        loop = build_loop(cfg_for(mode, lockstep=False))
        one(loop.on_state(state(0), 0.0))
        assert loop_status(loop) == ("ok", ""), mode


def test_estop_is_degraded() -> None:
    loop = build_loop(cfg_for("nominal", lockstep=False))
    loop.on_estop(True)
    assert loop_status(loop) == ("degraded", "e-stop: thrust 0")

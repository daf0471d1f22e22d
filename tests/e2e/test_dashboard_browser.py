"""The dashboard in a real headless Chromium, driving the real sim and MPC.

* The page loads with the robot (its URDF links in the client's scene tree, drawn by WebGL)
  and the five live charts (fed with data).
* Clicking Push with 15 N along +y makes the sim apply exactly (0, 15, 0) N (the state's push
  field), and the base's y velocity responds.
* Switching the controller mode in the page shows up in MpcDiagnostics.
* ``thrustwalk push`` prints the sim's accept (and applies it) or refusal (exit 1).
* Screenshots go to artifacts/ (gitignored) as test artifacts.
"""

from __future__ import annotations

import subprocess
import sys
import time
from typing import Any

import pytest

from shared.launcher import wait_until
from shared.messages import RobotState
from tests.e2e.conftest import ARTIFACTS, ROBOT, Stack

pytestmark = pytest.mark.e2e
PUSH = (0.0, 15.0, 0.0)

CLIENT_STATE_JS = """() => {
    const tp = window.__viserTestpoints || {};
    const nodes = Object.keys(window.__viserSceneTree ? window.__viserSceneTree.getState() : {});
    const plots = Object.values(tp.uplots || {});
    return {
        robot_links: nodes.filter(n => n.startsWith('/world/robot/')).length,
        draw_calls: tp.rendererInfo ? tp.rendererInfo.render.calls : 0,
        triangles: tp.rendererInfo ? tp.rendererInfo.render.triangles : 0,
        plots: plots.length,
        points: plots.map(p => p.chart.data && p.chart.data[0] ? p.chart.data[0].length : 0),
    };
}"""


def _client(page: Any) -> dict[str, Any]:
    out: dict[str, Any] = page.evaluate(CLIENT_STATE_JS)
    return out


def _states_since(stack: Stack, t0: float) -> list[RobotState]:
    with stack.lock:
        return [s for s in stack.states if s.t_s >= t0]


def test_page_shows_the_robot_and_live_charts(page: Any, stack: Stack) -> None:
    assert wait_until(lambda: _client(page)["robot_links"] >= 20, 120.0), _client(page)
    ok = wait_until(
        lambda: (c := _client(page))["plots"] == 5 and min(c["points"]) > 20, 180.0, 1.0
    )
    client = _client(page)
    assert ok, (client["points"], client)
    assert client["triangles"] > 1000, client  # the URDF's meshes were drawn
    page.screenshot(path=str(ARTIFACTS / "dashboard_loaded.png"))


def test_push_button_applies_exactly_that_push_and_y_velocity_responds(
    page: Any, stack: Stack
) -> None:
    page.get_by_label("force (N)").fill("15")
    page.get_by_label("duration (s)").fill("0.5")
    assert page.get_by_label("direction").input_value() == "+y"
    with stack.lock:
        t_click = stack.states[-1].t_s
    page.get_by_role("button", name="Push").click(force=True)
    page.get_by_text("accepted").first.wait_for()

    def pushed() -> list[RobotState]:
        return [s for s in _states_since(stack, t_click) if s.push_force_world_n != (0.0, 0.0, 0.0)]

    assert wait_until(lambda: bool(pushed()), 60.0), "the sim never applied the push"
    applied = pushed()
    assert {s.push_force_world_n for s in applied} == {PUSH}, "the sim applied another force"
    start = applied[0].t_s
    page.screenshot(path=str(ARTIFACTS / "dashboard_push.png"))
    assert wait_until(lambda: bool(_states_since(stack, start + 1.0)), 60.0)
    before = [s.base_lin_vel_m_s[1] for s in _states_since(stack, start - 1.0) if s.t_s < start]
    during = [s.base_lin_vel_m_s[1] for s in _states_since(stack, start) if s.t_s < start + 1.0]
    assert len(pushed()) * stack_dt(stack) == pytest.approx(0.5, abs=0.02)
    baseline = max(abs(v) for v in before)
    peak = max(during)
    assert peak > max(0.05, 3.0 * baseline), (baseline, peak)


def stack_dt(stack: Stack) -> float:
    """Seconds between consecutive states (the control period)."""
    with stack.lock:
        a, b = stack.states[-2], stack.states[-1]
    return (b.t_s - a.t_s) / max(b.tick - a.tick, 1)


def _push_cli(stack: Stack, force: str, duration: str) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "thrustwalk.cli.main", "push", "--force", force]
    cmd += [
        "--duration",
        duration,
        "--robot",
        ROBOT,
        "--set",
        f"zenoh.router_endpoint={stack.endpoint}",
    ]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)


def test_push_cli_prints_the_sims_accept_or_refusal(stack: Stack) -> None:
    with stack.lock:
        t0 = stack.states[-1].t_s
    done = _push_cli(stack, "0,-10,0", "0.3")
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.startswith("accepted"), done.stdout
    assert wait_until(
        lambda: any(s.push_force_world_n == (0.0, -10.0, 0.0) for s in _states_since(stack, t0)),
        60.0,
    )
    refused = _push_cli(stack, "0,500,0", "0.3")  # far above the sim's push limit
    assert refused.returncode == 1 and refused.stdout.startswith("refused"), refused.stdout


def test_controller_mode_switch_reaches_the_mpc(page: Any, stack: Stack) -> None:
    page.screenshot(path=str(ARTIFACTS / "dashboard.png"))
    for mode in ("none", "crd", "nominal"):
        t0 = time.monotonic()
        page.get_by_label("controller").click(force=True)
        page.get_by_role("option", name=mode, exact=True).click(force=True)

        def seen(mode: str = mode) -> bool:
            with stack.lock:
                return bool(stack.mpc) and stack.mpc[-1].mode_requested == mode

        assert wait_until(seen, 60.0), f"MpcDiagnostics never showed mode {mode}"
        with stack.lock:
            last = stack.mpc[-1]
        # crd may fall back to nominal when its prediction is late (realtime on a loaded
        # machine); the MPC then says why
        assert last.mode_used == mode or (mode == "crd" and last.fallback_reason), last
        print(f"mode {mode} reached the MPC {time.monotonic() - t0:.1f} s after the click")
    page.screenshot(path=str(ARTIFACTS / "dashboard_modes.png"))

"""``eval estop``: the judging on synthetic traces, and a short real run of two phases."""

from __future__ import annotations

import json

import numpy as np
import pytest

from thrustwalk.cli.main import main
from thrustwalk.experiments.estop import (
    EStopProtocol,
    Trace,
    engagement_ticks,
    judge,
    window_means,
)

HZ = 500


def _trace(
    *,
    height: float = 0.46,
    roll: float = 0.01,
    body: int = 0,
    speed_after: float = 0.2,
    fall_at: float | None = None,
) -> Trace:
    """4 s from t = 10 s; released at 11 s; forward speed 0 before, then ``speed_after``."""
    t = 10.0 + np.arange(4 * HZ + 1) / HZ
    h = np.full(t.shape, height)
    if fall_at is not None:
        h[t >= fall_at] = 0.05
    v = np.where(t > 11.5, speed_after, 0.0)
    return Trace(
        t_s=t.tolist(),
        height_m=h.tolist(),
        roll_rad=np.full(t.shape, roll).tolist(),
        pitch_rad=[0.0] * len(t),
        forward_m_s=v.tolist(),
        body_contacts=[body] * len(t),
    )


def _judge(tr: Trace, fell_after: bool = False) -> tuple[bool, bool, float | None]:
    out = judge(
        tr,
        index=0,
        phase=0.25,
        release_s=11.0,
        reference_m_s=0.2,
        stand_height_m=0.47,
        fell_after=fell_after,
        protocol=EStopProtocol(),
        dropped={},
    )
    return out.stopped, out.resumed, out.resume_s


def test_a_stop_on_the_legs_and_a_trot_within_the_limit_passes() -> None:
    stopped, resumed, resume_s = _judge(_trace())
    assert stopped and resumed
    # the 1 s mean reaches 0.9 x 0.2 m/s 0.9 s after the speed comes back at 11.5 s
    assert resume_s == pytest.approx(1.4, abs=0.01)


@pytest.mark.parametrize(
    ("trace", "why"),
    [
        (_trace(height=0.3), "below 0.7 x the stand height"),
        (_trace(roll=0.4), "tilted past 20 degrees"),
        (_trace(body=1), "a link other than a foot on the ground"),
    ],
)
def test_a_stop_off_its_legs_fails(trace: Trace, why: str) -> None:
    stopped, _, _ = _judge(trace)
    assert not stopped, why


def test_no_trot_or_a_fall_after_the_release_fails() -> None:
    assert _judge(_trace(speed_after=0.1))[1:] == (False, None)
    stopped, resumed, _ = _judge(_trace(fall_at=13.0), fell_after=True)
    assert stopped and not resumed


def test_window_means_and_engagement_ticks() -> None:
    t = np.arange(10) / 5.0  # 0.2 s apart
    means = window_means(t, np.arange(10.0), 1.0)  # 5 samples per window
    assert np.isnan(means[:5]).all()
    assert means[5:].tolist() == [3.0, 4.0, 5.0, 6.0, 7.0]
    assert engagement_ticks(100, 1.0 / 3.0, HZ, 4) == [100, 142, 183, 225]
    with pytest.raises(ValueError, match="do not fit"):
        engagement_ticks(0, 0.01, HZ, 10)


@pytest.mark.slow
def test_two_phases_stop_on_the_legs_and_trot_again(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["eval", "estop", "--phases", "2", "--settle-s", "2", "--hold-s", "1"]
    code = main([*argv, "--after-s", "3", "--jobs", "1", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert [t["phase"] for t in result["trials"]] == pytest.approx([0.0, 0.5], abs=0.02)
    for t in result["trials"]:
        assert t["stopped"] and t["resumed"], t
        assert t["dropped"]["cmd/joints:estop"] > 0  # the gait's commands were refused
    assert result["passed"] == 2 and code == 0
    assert result["controller"] == "crd" and result["estop"]["estop_pose"] == "centred"

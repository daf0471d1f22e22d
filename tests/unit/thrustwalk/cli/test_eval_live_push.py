"""``thrustwalk eval live-push`` prints the live rate beside the lockstep one, with n and source."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import pytest

from thrustwalk.cli import eval_live_push
from thrustwalk.experiments import live_push
from thrustwalk.experiments.live_push import LivePushResult, LiveTrial


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    eval_live_push.add_arguments(parser)
    return parser.parse_args(argv)


def _fake(plan: Any, protocol: Any, **_kw: Any) -> LivePushResult:
    assert plan.pushes == 2 and plan.force_n == 25.0 and protocol.window_s == 1.0
    trial = LiveTrial(index=0, direction="+x", wait_s=0.1, recovered=True, fell=False)
    return LivePushResult(
        live={"success_rate": 0.5, "n": 2, "n_recovered": 1, "n_fell": 1, "wilson95": [0.1, 0.9]},
        lockstep_sweep={
            "success_rate": 0.9938,
            "n": 160,
            "n_recovered": 159,
            "wilson95": [0.97, 1.0],
            "source": "docs/results/sweep40/crd.json",
        },
        comparison={"live_minus_lockstep": -0.49, "fisher_p_two_sided": 0.1, "same_model": True},
        realtime={},
        trials=[trial],
    )


def test_text_output_has_both_rates_and_json_goes_to_out(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    monkeypatch.setattr(live_push, "run_live_push", _fake)
    args = _parse(["--pushes", "2", "--protocol-set", "window_s=1.0", "--out", str(tmp_path)])
    assert eval_live_push.run(args) == 0
    text = capsys.readouterr().out
    assert "live (realtime stack):  0.5 (1 of 2 recovered, 1 fell" in text
    assert "lockstep sweep at 25 N: 0.9938 (159 of 160" in text
    assert "docs/results/sweep40/crd.json" in text
    doc = json.loads((tmp_path / "live_push.json").read_text())
    assert doc["eval"] == "live_push" and doc["trials"][0]["direction"] == "+x"

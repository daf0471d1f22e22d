"""``eval tumble``: its tables on a synthetic record, and how trials are set up (no physics)."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pytest

from shared.config import CONFIGS_DIR
from shared.config.stack import StackConfig
from thrustwalk.cli.main import main
from thrustwalk.experiments import tumble
from thrustwalk.experiments.grid import PushTrial
from thrustwalk.experiments.protocol import PushProtocol, load_protocol
from thrustwalk.experiments.tumble import Record, Settings, parse_case, report_lines


def _record() -> Record:
    """3 probes (2 on two feet, 1 on one) and 4 ticks; every foot is 0.1 off, the sim's
    contacts exact, the free body of the opposite sign."""
    rec = Record()
    for true, feet, thrust in (
        ([1.0, 2.0, 3.0, 4.0], 2, [30.0, 5.0, 5.0, 5.0]),  # prop 0 at its limit
        ([1.0, 2.0, 3.0, 4.0], 2, [5.0, 29.0, 5.0, 5.0]),  # prop 1 at its limit
        ([0.5, 0.5, 0.5, 0.5], 1, [10.0, 10.0, 10.0, 10.0]),
    ):
        t = np.array(true)
        rec.true.append(t)
        rec.model.append(np.array([t + 0.1, t, -t]))
        rec.feet.append(feet)
        rec.probe_thrust.append(np.array(thrust))
    for thrust, tilt in (
        ([30.0, 0.0, 0.0, 0.0], [0.1, 0.2, 0.3]),
        ([0.0, 0.0, 0.0, 29.0], [-0.3, -0.4, -0.5]),
        ([9.0, 9.0, 9.0, 9.0], [0.01, 0.02, 0.03]),
        ([9.0, 9.0, 9.0, 9.0], [-0.03, 0.04, -0.05]),
    ):
        rec.ticks.append(np.array([*thrust, *tilt]))
    return rec


def test_the_tables_of_a_known_record() -> None:
    lines = report_lines(_record(), 28.0)
    assert lines[0] == "3 probes; median |true - model| of the roll row [rad/s² per N]"
    assert lines[2].split() == ["1", "1", "0.100", "0.000", "1.000", "0.500"]
    assert lines[3].split() == ["2", "2", "0.100", "0.000", "5.000", "2.500"]
    assert lines[4] == "the prop with the most thrust, at >= 28 N (2 probes): median roll"
    # prop 0 of probe 0 (true 1) and prop 1 of probe 1 (true 2)
    assert lines[5] == "  true +1.500, every foot +1.600, sim's contacts +1.500, free body -1.500"
    assert lines[6].split(":")[0].strip() == "a prop at its limit"
    assert lines[6].split(":")[1].split(",") == [
        "      2 ticks",
        " median |roll| 11.5 deg",
        " |pitch| 17.2 deg",
        " |v_y| 0.40 m/s",
    ]  # medians of 0.1 and 0.3 rad, 0.2 and 0.4 rad, 0.3 and 0.5 m/s
    assert "2 ticks, median |roll| 1.1 deg, |pitch| 1.7 deg, |v_y| 0.04 m/s" in lines[7]
    assert len(lines) == 8


def test_an_empty_record_prints_nan_without_warnings() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lines = report_lines(Record(), 28.0)
    assert lines[0].startswith("0 probes") and "(0 probes)" in lines[2]
    assert "true +nan" in lines[3] and "0 ticks, median |roll| nan deg" in lines[4]


def test_cases_are_force_direction_seed() -> None:
    assert parse_case("23.75:+x:12") == (23.75, "+x", 12)
    for bad in ("23.75:+x", "23.75:up:1", "a:+x:1"):
        with pytest.raises(ValueError):
            parse_case(bad)


def test_overrides_reach_every_trial_and_its_onset(monkeypatch: pytest.MonkeyPatch) -> None:
    built: list[tuple[StackConfig, str]] = []
    ran: list[PushTrial] = []

    class FakeChain:
        def __init__(self, cfg: StackConfig, controller: str) -> None:
            built.append((cfg, controller))

    def fake_run(tr: PushTrial, chain: Any, s: Settings, out: Record) -> bool:
        ran.append(tr)
        return tr.seed == 12

    monkeypatch.setattr(tumble, "Chain", FakeChain)
    monkeypatch.setattr(tumble, "run_trial", fake_run)
    protocol = load_protocol(PushProtocol, "push", ("onset_s=2.0095", "phases=60"))
    outcomes: list[tuple[str, bool]] = []
    tumble.run_tumbles(
        ["23.75:+x:12", "28.75:-x:0"],
        protocol,
        "crd",
        Settings(),
        overrides=("gait.gaits.trot.frequency_hz=2.0",),
        configs_dir=CONFIGS_DIR,
        on_trial=lambda case, fell: outcomes.append((case, fell)),
    )
    assert outcomes == [("23.75:+x:12", True), ("28.75:-x:0", False)]
    cfg, core = built[0]
    assert core == "crd" and cfg.mpc.mode == "crd"
    assert cfg.gait.gaits[cfg.scenario.gait].frequency_hz == 2.0
    assert ran[0].onset_s == round(2.0095 + 12 / 60 * 0.5, 6)  # a 2.0 Hz period is 0.5 s
    assert (ran[1].force_n, ran[1].direction, ran[1].onset_s) == (28.75, "-x", 2.0095)


def test_a_malformed_case_is_refused_before_anything_runs(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["eval", "tumble", "23.75:+x:12", "30:sideways:1"]) == 2
    assert "FORCE:DIRECTION:SEED" in capsys.readouterr().err

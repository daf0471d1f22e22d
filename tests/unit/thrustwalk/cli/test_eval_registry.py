"""``thrustwalk eval``: the diagnostics are subcommands, and ``eval all`` never runs them."""

from __future__ import annotations

from pathlib import Path

import pytest

from thrustwalk.cli.eval import EVALS
from thrustwalk.cli.main import build_parser
from thrustwalk.experiments.suite import SUITE, run_suite

DIAGNOSTICS = (
    "sweep-paired",
    "sweep-subgrids",
    "tumble",
    "residual-memory",
    "feature-range",
    "estop",
)


def test_every_diagnostic_is_an_eval_subcommand_outside_the_suite() -> None:
    assert set(DIAGNOSTICS) <= set(EVALS)
    assert not set(DIAGNOSTICS) & set(SUITE)
    on_demand = {"live-push", "estop", "kill"}  # checks of the live stack and its safety, by hand
    assert set(SUITE) | {"all", *on_demand, *DIAGNOSTICS} == set(EVALS)
    parser = build_parser()
    args = parser.parse_args(["eval", "sweep-paired", "a.json:crd", "b.json:nominal"])
    assert args.sweeps == ["a.json:crd", "b.json:nominal"]
    args = parser.parse_args(["eval", "tumble", "20:+x:0", "--set", "a=1", "--protocol-set", "b=2"])
    assert (args.cases, args.overrides, args.protocol_overrides) == (["20:+x:0"], ["a=1"], ["b=2"])


def test_eval_all_refuses_a_diagnostic(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_suite(tmp_path / "out", only=["sweep-paired"]) == 2
    assert "unknown evals ['sweep-paired']" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # nothing ran, nothing was written

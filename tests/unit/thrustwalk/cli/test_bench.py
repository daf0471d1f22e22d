"""``thrustwalk bench`` picks its entries: the default set leaves out the opt-in ones."""

from __future__ import annotations

import pytest

from thrustwalk.cli.bench import BENCHES, OPT_IN, selected


def test_default_runs_every_bench_but_the_opt_in_ones() -> None:
    assert "dashboard_rtf" in OPT_IN
    assert selected(None) == [name for name in BENCHES if name not in OPT_IN]
    assert "gait" in selected(None) and "dashboard_rtf" not in selected(None)


def test_only_names_run_in_registry_order_and_unknown_names_are_refused() -> None:
    assert selected(["dashboard_rtf", "gait"]) == ["gait", "dashboard_rtf"]
    with pytest.raises(ValueError, match="unknown bench"):
        selected(["gait", "nope"])


def test_the_stack_and_its_single_figures_are_opt_in() -> None:
    for name in ("stack", "stack_realtime", "stack_realtime_page", "sim_tick_us", "inproc_rtf"):
        assert name in BENCHES and name in OPT_IN
    assert "state_codec_us" in selected(None)
    assert selected(["stack"]) == ["stack"]

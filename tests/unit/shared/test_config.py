"""Config loading: includes, --set overrides (YAML values), errors that name file and field."""

from __future__ import annotations

from pathlib import Path

import pytest

from shared.config import CONFIGS_DIR, ConfigError, load_stack
from shared.config.loader import parse_override


def test_default_stack_loads_and_is_frozen() -> None:
    cfg = load_stack()
    assert cfg.processes[0] == cfg.plant
    with pytest.raises(AttributeError):
        cfg.robot = "other"  # type: ignore[misc]


def test_override_values_are_yaml() -> None:
    cfg = load_stack(
        [
            "rates.mpc_hz=50",
            "scenario.pushes=[{start_s: 2.0, duration_s: 0.5, force_n: [0, -20, 0]}]",
            "services=[gait]",
        ]
    )
    assert cfg.rates.mpc_hz == 50
    assert cfg.scenario.pushes[0].force_n == (0.0, -20.0, 0.0)
    assert cfg.services == ("gait",)


def test_scenario_by_name_and_override_after_it() -> None:
    cfg = load_stack(["scenario.duration_s=3"], scenario="stand")
    assert cfg.scenario.name == "stand" and cfg.scenario.duration_s == 3.0


@pytest.mark.parametrize(
    ("override", "needle"),
    [
        (
            "rates.control_hz=abc",
            "--set rates.control_hz=abc: field rates.control_hz: Expected `int`",
        ),
        ("sim.no_such_field=1", "field sim.no_such_field: unknown field"),
        ("scenario.duration_s=-1", "field scenario.duration_s"),
    ],
)
def test_errors_name_the_source_and_field(override: str, needle: str) -> None:
    with pytest.raises(ConfigError) as err:
        load_stack([override])
    assert needle in str(err.value)


def test_error_in_an_included_file_names_that_file(tmp_path: Path) -> None:
    (tmp_path / "scenarios").mkdir()
    (tmp_path / "stack.yaml").write_text("scenario: scenarios/bad.yaml\n")
    (tmp_path / "scenarios" / "bad.yaml").write_text("name: bad\nduration_s: fast\n")
    with pytest.raises(ConfigError) as err:
        load_stack(configs_dir=tmp_path)
    assert str(tmp_path / "scenarios" / "bad.yaml") in str(err.value)
    assert "scenario.duration_s" in str(err.value)


def test_missing_include_and_bad_override_syntax() -> None:
    with pytest.raises(ConfigError, match="file not found"):
        load_stack(["scenario=scenarios/nope.yaml"])
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        parse_override("no-equals-sign")


def test_floats_without_a_dot_are_numbers(tmp_path: Path) -> None:
    assert parse_override("mpc.crd.thrust_weight=3e-3") == (["mpc", "crd", "thrust_weight"], 0.003)
    assert parse_override("a=-1E+5")[1] == -1e5
    assert parse_override("a=1.5e-3")[1] == 0.0015
    assert parse_override("a=12")[1] == 12  # still an int
    assert parse_override("a=e5")[1] == "e5"  # not a number
    assert load_stack(["mpc.crd.thrust_weight=3e-3"]).mpc.crd.thrust_weight == 0.003
    (tmp_path / "stack.yaml").write_text("lockstep:\n  reply_timeout_s: 2e1\n")
    assert load_stack(configs_dir=tmp_path).lockstep.reply_timeout_s == 20.0


def test_rates_must_divide() -> None:
    with pytest.raises(ConfigError, match="multiple"):
        load_stack(["rates.mpc_hz=300"])


def test_every_scenario_file_loads() -> None:
    for path in sorted((CONFIGS_DIR / "scenarios").glob("*.yaml")):
        assert load_stack(scenario=path.stem).scenario.name == path.stem

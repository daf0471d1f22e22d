"""``eval sweep-paired``: paired counts and sign-test p of two sweeps, trial for trial."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.unit.thrustwalk.experiments.sweeps import write_sweep
from thrustwalk.cli.main import main
from thrustwalk.experiments.paired import (
    PairedCount,
    load_outcomes,
    paired_table,
    parse_file_controller,
)
from thrustwalk.experiments.report import Trial

RESULTS = Path(__file__).resolve().parents[4] / "docs" / "results"

# 10 N: both recover everything. 20 N +y: A recovers seeds 0-5, B seeds 0-1 and 6: A alone on
# 4 trials (2-5), B alone on 1 (6). 20 N -x: neither recovers seed 3, B alone on seed 2.
A: dict[Trial, bool] = {(10.0, d, s): True for d in ("+y", "-x") for s in range(8)}
B = dict(A)
A |= {(20.0, "+y", s): s <= 5 for s in range(8)} | {
    (20.0, "-x", s): s not in (2, 3) for s in range(8)
}
B |= {(20.0, "+y", s): s in (0, 1, 6) for s in range(8)} | {
    (20.0, "-x", s): s != 3 for s in range(8)
}


def test_sign_test_p_of_known_counts() -> None:
    # two-sided exact binomial: 2 * P(X <= 1 | n = 5) = 2 * 6 / 32; 2 * P(X <= 1 | n = 6) = 14/64
    assert PairedCount(10, 5, 2, 4, 1).p == pytest.approx(12 / 32)
    assert PairedCount(10, 5, 2, 5, 1).p == pytest.approx(14 / 64)
    assert PairedCount(10, 5, 5, 0, 0).p == 1.0
    assert PairedCount(10, 5, 5, 3, 3).p == 1.0  # capped


def test_paired_counts_per_cell(tmp_path: Path) -> None:
    path = write_sweep(tmp_path / "sweep.json", {"crd": A, "nominal": B})
    table = dict(paired_table(load_outcomes(path, "crd"), load_outcomes(path, "nominal")))
    assert list(table) == [
        "all", "10 N", "20 N", "+y", "-x", "10 N +y", "10 N -x", "20 N +y", "20 N -x",
    ]  # fmt: skip
    assert table["all"] == PairedCount(trials=32, a=28, b=26, only_a=4, only_b=2)
    assert table["10 N"] == PairedCount(16, 16, 16, 0, 0)
    assert table["20 N +y"] == PairedCount(8, 6, 3, 4, 1)
    assert table["20 N -x"] == PairedCount(8, 6, 7, 0, 1)
    assert table["-x"] == PairedCount(16, 14, 15, 0, 1)
    assert table["20 N +y"].p == pytest.approx(12 / 32)


def test_only_trials_in_both_sweeps_are_paired(tmp_path: Path) -> None:
    extra = A | {(30.0, "+y", 0): True}
    a = load_outcomes(write_sweep(tmp_path / "a.json", {"crd": extra}), "crd")
    b = load_outcomes(write_sweep(tmp_path / "b.json", {"nominal": B}), "nominal")
    table = dict(paired_table(a, b))
    assert table["all"].trials == 32 and "30 N" not in table


def test_file_and_controller_arguments(tmp_path: Path) -> None:
    assert parse_file_controller("/tmp/v4:3/sweep.json:crd") == (
        Path("/tmp/v4:3/sweep.json"),
        "crd",
    )
    with pytest.raises(ValueError, match="FILE:CONTROLLER"):
        parse_file_controller("sweep.json")
    path = write_sweep(tmp_path / "sweep.json", {"crd": A})
    with pytest.raises(ValueError, match="no controller 'nominal'"):
        load_outcomes(path, "nominal")


def test_the_command_prints_the_table_in_either_form(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_sweep(tmp_path / "sweep.json", {"crd": A, "nominal": B})
    assert main(["eval", "sweep-paired", str(path), "crd", "nominal"]) == 0
    one_file = capsys.readouterr().out
    assert main(["eval", "sweep-paired", f"{path}:crd", f"{path}:nominal"]) == 0
    assert capsys.readouterr().out == one_file
    rows = {line[:12].strip(): line[12:].split() for line in one_file.splitlines()[1:]}
    assert rows["all"] == ["32", "28", "26", "4", "2", "0.688"]  # p = 2 * 22 / 64
    assert rows["20 N +y"] == ["8", "6", "3", "4", "1", "0.375"]
    assert main(["eval", "sweep-paired", str(path)]) == 2


def test_the_shipped_40_onset_sweep_gives_the_cited_numbers() -> None:
    # docs/results/reading.md: "the CRD leads 1156 to 1142 of 1280 (33 / 19, p = 0.070)",
    # "+x pushes (15 / 1, p = 0.001)", "at 30 N (147 against 134, 14 / 1, p = 0.001)"
    crd = load_outcomes(RESULTS / "sweep40" / "crd.json", "crd")
    nominal = load_outcomes(RESULTS / "sweep40" / "nominal.json", "nominal")
    table = dict(paired_table(crd, nominal))
    assert table["all"] == PairedCount(1280, 1156, 1142, 33, 19)
    assert round(table["all"].p, 3) == 0.070
    assert (table["+x"].only_a, table["+x"].only_b, round(table["+x"].p, 3)) == (15, 1, 0.001)
    assert table["30 N"] == PairedCount(160, 147, 134, 14, 1)

"""``eval sweep-subgrids``: the sweep's two checks on the 5-onset grids of a many-onset sweep."""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from tests.unit.thrustwalk.experiments.sweeps import write_sweep
from thrustwalk.cli.main import main
from thrustwalk.experiments.paired import load_outcomes
from thrustwalk.experiments.report import Trial
from thrustwalk.experiments.subgrids import check, per_onset, subgrids

RESULTS = Path(__file__).resolve().parents[4] / "docs" / "results"
SEEDS = range(10)  # 10 onsets: two equally spaced 5-onset grids, {0, 2, 4, 6, 8} and {1, 3, ...}


def _level() -> dict[Trial, bool]:
    return {(f, d, s): True for f in (10.0, 20.0) for d in ("+y", "-y") for s in SEEDS}


def test_a_grid_passes_exactly_when_it_holds_the_one_onset_a_wins() -> None:
    a, b = _level(), _level()
    b[(20.0, "-y", 3)] = False  # A alone recovers (20 N, -y, onset 3): every other trial is level
    res = subgrids(a, b, random_subsets=2000, seed=7)
    assert [g.passed for g in res.grids] == [False, True] and res.grids_passed == 1
    assert res.grids[0].overall is False and res.grids[0].every_force is True  # level: A = B
    assert res.grids[1].per_force == [(10, 10), (10, 9)]
    # a random subset passes iff it draws onset 3: the same draws, counted independently
    rng = random.Random(7)
    assert res.random_passed == sum(3 in rng.sample(list(SEEDS), 5) for _ in range(2000))
    assert 900 < res.random_passed < 1100  # half of the subsets hold onset 3


def test_a_force_where_b_leads_fails_every_force_but_not_overall() -> None:
    a, b = _level(), _level()
    b[(20.0, "+y", 1)] = b[(20.0, "-y", 1)] = False  # A +2 at 20 N on onset 1
    a[(10.0, "+y", 3)] = False  # B +1 at 10 N on onset 3
    counts = per_onset(a, b)
    assert counts[10.0][3] == (1, 2) and counts[20.0][1] == (2, 0)
    odd = check(counts, {1, 3, 5, 7, 9})
    assert (odd.every_force, odd.overall, odd.passed) == (False, True, False)
    assert odd.per_force == [(9, 10), (10, 8)]
    assert check(counts, {1, 5}).passed and not check(counts, {3, 5}).passed


def test_sweeps_that_cannot_be_cut_into_grids_are_refused() -> None:
    a = _level()
    with pytest.raises(ValueError, match="same trials"):
        subgrids(a, {k: v for k, v in a.items() if k[2] != 9})
    short = {k: v for k, v in a.items() if k[2] < 8}  # 8 onsets: not a multiple of 5
    with pytest.raises(ValueError, match="multiple of 5"):
        subgrids(short, short)
    gap = {k: v for k, v in a.items() if k[2] != 0}  # seeds 1..9
    with pytest.raises(ValueError, match=r"seeds 0\.\.N-1"):
        subgrids(gap, gap, onsets_per_grid=3)


def test_the_command_prints_grids_and_random_share(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a, b = _level(), _level()
    b[(20.0, "-y", 3)] = False
    path = write_sweep(tmp_path / "sweep.json", {"crd": a, "nominal": b})
    argv = ["eval", "sweep-subgrids", f"{path}:crd", f"{path}:nominal", "--subsets", "100"]
    assert main(argv) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "2 equally spaced 5-onset grids; per force crd / nominal"
    assert out[1] == "offset 0: every force True  overall False 10/10 10/10"
    assert out[2] == "offset 1: every force True  overall True  10/10 10/9"
    assert out[3] == "both checks pass on 1 of 2 grids"
    assert out[4].startswith("random 5-onset subsets (seed 0): both pass on 0.")
    assert main(["eval", "sweep-subgrids", f"{path}:crd", f"{path}:none"]) == 2


def test_the_shipped_40_onset_sweep_gives_the_cited_numbers() -> None:
    # docs/results/reading.md: "both checks pass on 3 of the 8 five-onset grids inside the
    # 40-onset sweep and on 39.0 % of 20 000 random 5-onset subsets"
    crd = load_outcomes(RESULTS / "sweep40" / "crd.json", "crd")
    nominal = load_outcomes(RESULTS / "sweep40" / "nominal.json", "nominal")
    res = subgrids(crd, nominal)
    assert (res.grids_passed, len(res.grids)) == (3, 8)
    assert [k for k, g in enumerate(res.grids) if g.passed] == [0, 2, 5]
    assert res.random_subsets == 20000 and round(res.random_passed / 20000, 3) == 0.390

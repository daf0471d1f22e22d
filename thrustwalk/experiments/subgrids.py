"""How often the sweep's two checks pass on 5-onset grids drawn from a many-onset sweep.

``thrustwalk eval sweep`` runs 5 push onsets per (force, direction) cell and checks two claims
(thrustwalk/experiments/push.py ``sweep_checks``): A at least B at every force, and A above B
over the grid. Whether a pass says something about the controllers or about the 5 onsets it
happened to draw is measured here. A sweep with N onsets per cell (``--protocol-set
phases=N`` and seeds 0..N-1: onsets spread evenly over one gait period) contains N / 5
equally spaced 5-onset grids, one per phase offset k: seeds {k, k + N/5, ..., k + 4 N/5}.
The 5-onset sweep is offset 0 (its trials are, trial for trial, the 40-onset sweep's seeds 0,
8, 16, 24, 32). Each grid is checked, and so is a number of random 5-onset subsets (seeded).
Every force has the same number of trials per controller, so comparing counts is comparing the
success rates ``sweep_checks`` compares.
"""

from __future__ import annotations

import random
from collections.abc import Collection
from dataclasses import dataclass

from thrustwalk.experiments.paired import Outcomes

GRID_ONSETS = 5
RANDOM_SUBSETS = 20000
RANDOM_SEED = 0

#: (A's successes, B's successes) of some trials.
Cell = tuple[int, int]
#: force -> seed -> (A, B) successes over the directions of that (force, onset).
OnsetCounts = dict[float, dict[int, Cell]]


def per_onset(a: Outcomes, b: Outcomes) -> OnsetCounts:
    """Successes per force and onset, summed over the directions (``b`` has ``a``'s trials)."""
    counts: OnsetCounts = {}
    for (force, direction, seed), ok in a.items():
        n_a, n_b = counts.setdefault(force, {}).get(seed, (0, 0))
        counts[force][seed] = (n_a + ok, n_b + b[(force, direction, seed)])
    return counts


@dataclass(frozen=True)
class GridCheck:
    """The two checks on the trials of some onsets, and the per-force successes behind them."""

    every_force: bool  # A >= B at every force
    overall: bool  # A > B over the grid
    per_force: list[Cell]  # in increasing force

    @property
    def passed(self) -> bool:
        """Both checks pass."""
        return self.every_force and self.overall


def check(counts: OnsetCounts, seeds: Collection[int]) -> GridCheck:
    """The checks on the trials of ``seeds``."""
    per_force = [
        (sum(by_seed[s][0] for s in seeds), sum(by_seed[s][1] for s in seeds))
        for _, by_seed in sorted(counts.items())
    ]
    return GridCheck(
        every_force=all(n_a >= n_b for n_a, n_b in per_force),
        overall=sum(n_a for n_a, _ in per_force) > sum(n_b for _, n_b in per_force),
        per_force=per_force,
    )


@dataclass(frozen=True)
class Subgrids:
    """The equally spaced grids (by offset) and the random subsets' pass count."""

    grids: list[GridCheck]
    random_passed: int
    random_subsets: int

    @property
    def grids_passed(self) -> int:
        """Equally spaced grids on which both checks pass."""
        return sum(g.passed for g in self.grids)


def subgrids(
    a: Outcomes,
    b: Outcomes,
    *,
    onsets_per_grid: int = GRID_ONSETS,
    random_subsets: int = RANDOM_SUBSETS,
    seed: int = RANDOM_SEED,
) -> Subgrids:
    """Check every equally spaced grid and ``random_subsets`` random ones (``random.Random(seed)``).

    Raises ValueError unless both sweeps ran the same trials with seeds 0..N-1, N a multiple
    of ``onsets_per_grid`` (or without a random subset to draw).
    """
    if random_subsets < 1:
        raise ValueError(f"random_subsets must be at least 1, got {random_subsets}")
    if set(a) != set(b):
        raise ValueError("the two sweeps do not have the same trials")
    onsets = sorted({t[2] for t in a})
    if onsets != list(range(len(onsets))) or len(onsets) % onsets_per_grid:
        raise ValueError(f"need seeds 0..N-1 with N a multiple of {onsets_per_grid}, got {onsets}")
    stride = len(onsets) // onsets_per_grid
    counts = per_onset(a, b)
    grids = [check(counts, {k + stride * i for i in range(onsets_per_grid)}) for k in range(stride)]
    rng = random.Random(seed)
    hits = sum(
        check(counts, rng.sample(onsets, onsets_per_grid)).passed for _ in range(random_subsets)
    )
    return Subgrids(grids=grids, random_passed=hits, random_subsets=random_subsets)

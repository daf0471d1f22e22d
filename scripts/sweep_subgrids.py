"""How often the issue's sweep checks pass on 5-onset grids drawn from a many-onset sweep.

The issue's grid runs 5 push onsets per (force, direction) cell. A sweep with N onsets per cell
(``--protocol-set phases=N``, seeds 0..N-1, onsets spread evenly over one trot period) contains
N / 5 equally spaced 5-onset grids, one per phase offset k: seeds {k, k + N/5, ..., k + 4 N/5}.
The issue's grid is offset 0 (the 5-seed sweep's trials are, trial for trial, the 40-onset
sweep's seeds 0, 8, 16, 24, 32). Each grid is evaluated with the two checks of ``eval sweep``
(A at least B at every force; A above B over the grid), and so is a number of random 5-onset
subsets, to say how much of a pass or a fail is the choice of onsets.

    .venv/bin/python scripts/sweep_subgrids.py docs/results/sweep40/crd.json:crd \
        docs/results/sweep40/nominal.json:nominal
"""

from __future__ import annotations

import random
import sys

from sweep_paired import Trial, file_controller, outcomes

GRID_ONSETS = 5
RANDOM_SUBSETS = 20000
RANDOM_SEED = 0

Cell = tuple[int, int]


def per_onset(a: dict[Trial, bool], b: dict[Trial, bool]) -> dict[float, dict[int, Cell]]:
    """force -> seed -> (A, B) successes over the directions of that (force, onset)."""
    counts: dict[float, dict[int, Cell]] = {}
    for (force, _, seed), ok in a.items():
        n_a, n_b = counts.setdefault(force, {}).get(seed, (0, 0))
        counts[force][seed] = (n_a + ok, n_b + b[(force, _, seed)])
    return counts


def checks(
    counts: dict[float, dict[int, Cell]], seeds: set[int] | list[int]
) -> tuple[bool, bool, list[Cell]]:
    """(A >= B at every force, A > B overall, per-force successes) on the trials of ``seeds``."""
    cells = [
        (sum(by_seed[s][0] for s in seeds), sum(by_seed[s][1] for s in seeds))
        for _, by_seed in sorted(counts.items())
    ]
    every = all(n_a >= n_b for n_a, n_b in cells)
    overall = sum(n_a for n_a, _ in cells) > sum(n_b for _, n_b in cells)
    return every, overall, cells


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    (a_path, a_name), (b_path, b_name) = map(file_controller, argv)
    a, b = outcomes(a_path, a_name), outcomes(b_path, b_name)
    if set(a) != set(b):
        raise SystemExit("the two sweeps do not have the same trials")
    onsets = sorted({t[2] for t in a})
    if onsets != list(range(len(onsets))) or len(onsets) % GRID_ONSETS:
        raise SystemExit(f"need seeds 0..N-1 with N a multiple of {GRID_ONSETS}, got {onsets}")
    stride = len(onsets) // GRID_ONSETS
    counts = per_onset(a, b)
    print(f"{stride} equally spaced {GRID_ONSETS}-onset grids; per force {a_name} / {b_name}")
    passed = 0
    for k in range(stride):
        every, overall, cells = checks(counts, {k + stride * i for i in range(GRID_ONSETS)})
        passed += every and overall
        per_force = " ".join(f"{n_a}/{n_b}" for n_a, n_b in cells)
        print(f"offset {k}: every force {every!s:<5} overall {overall!s:<5} {per_force}")
    print(f"both checks pass on {passed} of {stride} grids")
    rng = random.Random(RANDOM_SEED)
    hits = sum(
        all(checks(counts, rng.sample(onsets, GRID_ONSETS))[:2]) for _ in range(RANDOM_SUBSETS)
    )
    print(
        f"random {GRID_ONSETS}-onset subsets (seed {RANDOM_SEED}): both pass on "
        f"{hits / RANDOM_SUBSETS:.3f} of {RANDOM_SUBSETS}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

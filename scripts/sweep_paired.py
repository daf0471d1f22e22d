"""Paired comparison of two controllers in sweep JSONs: per force and direction, how many trials
only A / only B recovers, with a two-sided sign test on those discordant trials.

The sweep's trials are paired (same force, direction and onset for every controller), so the
discordant counts, not the two success rates, say whether one controller is better in a cell.

    .venv/bin/python scripts/sweep_paired.py docs/results/sweep.json crd nominal
    .venv/bin/python scripts/sweep_paired.py A.json:crd B.json:nominal   # controllers in two files
"""

from __future__ import annotations

import json
import math
import sys
from collections import defaultdict
from pathlib import Path

Trial = tuple[float, str, int]


def sign_test_p(n_a: int, n_b: int) -> float:
    """Two-sided exact binomial p of n_a against n_b discordant trials (p = 1/2)."""
    n = n_a + n_b
    if n == 0:
        return 1.0
    tail: float = sum(math.comb(n, k) for k in range(min(n_a, n_b) + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def outcomes(path: Path, controller: str) -> dict[Trial, bool]:
    """recovered per (force, direction, seed) of one controller in one sweep JSON."""
    doc = json.loads(path.read_text())
    episodes = doc["controllers"][controller]["episodes"]
    return {(e["force_n"], e["direction"], e["seed"]): bool(e["recovered"]) for e in episodes}


def file_controller(spec: str) -> tuple[Path, str]:
    path, sep, name = spec.rpartition(":")
    if not sep:
        raise SystemExit(f"{spec}: give FILE:CONTROLLER")
    return Path(path), name


def main(argv: list[str]) -> int:
    if len(argv) == 3:
        (a_path, a_name), (b_path, b_name) = (Path(argv[0]), argv[1]), (Path(argv[0]), argv[2])
    elif len(argv) == 2:
        (a_path, a_name), (b_path, b_name) = map(file_controller, argv)
    else:
        print(__doc__, file=sys.stderr)
        return 2
    a, b = outcomes(a_path, a_name), outcomes(b_path, b_name)
    common = sorted(set(a) & set(b))
    if len(common) != len(a) or len(common) != len(b):
        print(f"warning: {len(a)} / {len(b)} trials, {len(common)} in both", file=sys.stderr)
    groups: dict[str, list[Trial]] = defaultdict(list)
    for trial in common:
        groups["all"].append(trial)
        groups[f"{trial[0]:g} N"].append(trial)
        groups[trial[1]].append(trial)
        groups[f"{trial[0]:g} N {trial[1]}"].append(trial)
    print(
        f"{'cell':<12} {'n':>5} {a_name:>8} {b_name:>8} {'only ' + a_name:>12} "
        f"{'only ' + b_name:>12} {'p':>6}"
    )
    for key, trials in groups.items():
        n_a = sum(a[t] for t in trials)
        n_b = sum(b[t] for t in trials)
        only_a = sum(a[t] and not b[t] for t in trials)
        only_b = sum(b[t] and not a[t] for t in trials)
        print(
            f"{key:<12} {len(trials):>5} {n_a:>8} {n_b:>8} {only_a:>12} {only_b:>12} "
            f"{sign_test_p(only_a, only_b):>6.3f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""Two controllers' push-recovery sweeps compared trial for trial: paired counts and sign tests.

The sweep's trials are paired: every controller runs the same force, direction and onset
(seed). So whether one controller is better in a cell is a question about the discordant
trials, the ones only A or only B recovers, not about the two success rates: with 33 trials
only A recovers and 19 only B, a two-sided sign test (p = 1/2 under "no difference") gives
p = 0.070. This measures those counts over the whole sweep, per force, per direction and per
(force, direction) cell, from the sweep JSONs ``thrustwalk eval sweep`` writes
(``OUT/sweep.json``, one or several controllers each). docs/decisions.md reads its claims
about one setting against another off these numbers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from thrustwalk.experiments.grid import DIRECTIONS
from thrustwalk.experiments.report import Trial, sign_test_p, trial_outcomes
from thrustwalk.experiments.results import decode

Outcomes = dict[Trial, bool]


def parse_file_controller(spec: str) -> tuple[Path, str]:
    """``FILE:CONTROLLER`` -> (path, controller); ValueError without the colon."""
    path, sep, name = spec.rpartition(":")
    if not sep or not path or not name:
        raise ValueError(f"{spec}: give FILE:CONTROLLER")
    return Path(path), name


def load_outcomes(path: Path, controller: str) -> Outcomes:
    """recovered per (force, direction, seed) of ``controller`` in the sweep JSON ``path``."""
    result = decode(path.read_bytes())
    if controller not in result.controllers:
        known = ", ".join(result.controllers)
        raise ValueError(f"{path} has no controller {controller!r} (it has {known})")
    return trial_outcomes(result, controller)


@dataclass(frozen=True)
class PairedCount:
    """One cell: trials run by both, successes of each, and the discordant trials."""

    trials: int
    a: int  # trials A recovers
    b: int
    only_a: int  # trials A recovers and B does not
    only_b: int

    @property
    def p(self) -> float:
        """Two-sided sign test of ``only_a`` against ``only_b``."""
        return sign_test_p(self.only_a, self.only_b)


def paired_count(a: Outcomes, b: Outcomes, trials: Sequence[Trial]) -> PairedCount:
    """The counts of ``trials`` (each in both ``a`` and ``b``)."""
    return PairedCount(
        trials=len(trials),
        a=sum(a[t] for t in trials),
        b=sum(b[t] for t in trials),
        only_a=sum(a[t] and not b[t] for t in trials),
        only_b=sum(b[t] and not a[t] for t in trials),
    )


def _direction_order(direction: str) -> int:
    order = list(DIRECTIONS)
    return order.index(direction) if direction in order else len(order)


def cells(trials: Sequence[Trial]) -> list[tuple[str, list[Trial]]]:
    """``all``, then per force, per direction and per (force, direction), in that order."""
    forces = sorted({t[0] for t in trials})
    directions = sorted({t[1] for t in trials}, key=lambda d: (_direction_order(d), d))
    out: list[tuple[str, list[Trial]]] = [("all", list(trials))]
    out += [(f"{f:g} N", [t for t in trials if t[0] == f]) for f in forces]
    out += [(d, [t for t in trials if t[1] == d]) for d in directions]
    for f in forces:
        for d in directions:
            chosen = [t for t in trials if t[0] == f and t[1] == d]
            if chosen:
                out.append((f"{f:g} N {d}", chosen))
    return out


def paired_table(a: Outcomes, b: Outcomes) -> list[tuple[str, PairedCount]]:
    """Every cell of the trials both sweeps ran, with its counts."""
    common = sorted(set(a) & set(b))
    return [(name, paired_count(a, b, chosen)) for name, chosen in cells(common)]

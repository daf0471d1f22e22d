"""Small synthetic sweep documents (the JSON ``thrustwalk eval sweep`` writes) for the tests."""

from __future__ import annotations

from pathlib import Path

from thrustwalk.experiments.report import Trial
from thrustwalk.experiments.results import ControllerResult, EvalResult, encode


def write_sweep(path: Path, outcomes: dict[str, dict[Trial, bool]]) -> Path:
    """A sweep JSON with one episode row per trial of each controller."""
    controllers = {
        name: ControllerResult(
            metrics=None,
            seeds=sorted({t[2] for t in trials}),
            config_hash="0" * 16,
            episodes=[
                {"force_n": f, "direction": d, "seed": s, "recovered": ok}
                for (f, d, s), ok in trials.items()
            ],
        )
        for name, trials in outcomes.items()
    }
    doc = EvalResult(
        eval="sweep",
        title="sweep",
        command=["thrustwalk", "eval", "sweep"],
        backend="inproc",
        wall_s=1.0,
        protocol={},
        controllers=controllers,
    )
    path.write_bytes(encode(doc))
    return path

"""Arguments and output every ``thrustwalk eval`` experiment (push, sweep, cat, trot, transfer,
all) shares: ``--json``, ``--out DIR``, ``--jobs``, ``--scheduler`` (run the episodes on a Dask
cluster, thrustwalk/cluster.py), ``--backend``, ``--controllers``, ``--set`` (stack overrides
for every episode) and ``--protocol-set`` (experiment overrides, e.g.
``--protocol-set sweep.seeds=[0]``)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from shared.config import CONFIGS_DIR
from thrustwalk.cluster import add_scheduler_argument, scheduler_address

if TYPE_CHECKING:
    from thrustwalk.experiments.common import RunOptions
    from thrustwalk.experiments.protocol import Controller
    from thrustwalk.experiments.results import EvalResult

DEFAULT_OUT = Path("artifacts/eval")


def add_common(parser: argparse.ArgumentParser, *, backend: str = "stack") -> None:
    """The shared arguments (``backend``: this eval's default)."""
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="directory for JSON + plots")
    parser.add_argument("--jobs", type=int, default=2, help="episodes run at the same time")
    add_scheduler_argument(parser)
    parser.add_argument(
        "--backend",
        choices=("stack", "inproc"),
        default=backend,
        help="stack: one process per service (run_episode); inproc: the same cores in one "
        f"process (default {backend})",
    )
    parser.add_argument(
        "--controllers", default=None, help="comma-separated subset, e.g. none,nominal"
    )
    add_override_args(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_override_args(parser: argparse.ArgumentParser, *, protocol: bool = True) -> None:
    """``--configs``, ``--set KEY=VALUE`` (stack config) and, with ``protocol``,
    ``--protocol-set KEY=VALUE`` (the experiment's configs/experiments/*.yaml), repeatable."""
    parser.add_argument("--configs", type=Path, default=CONFIGS_DIR, help="configs directory")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="stack config override for every episode (as thrustwalk run --set)",
    )
    if protocol:
        parser.add_argument(
            "--protocol-set",
            dest="protocol_overrides",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="override a field of the experiment (configs/experiments/*.yaml)",
        )


def options(args: argparse.Namespace) -> RunOptions:
    """The RunOptions the arguments describe."""
    from thrustwalk.experiments.common import RunOptions  # noqa: PLC0415

    return RunOptions(
        backend=args.backend,
        n_jobs=max(1, args.jobs),
        scheduler=scheduler_address(args.scheduler),
        overrides=tuple(args.overrides),
        out_dir=args.out,
        configs_dir=args.configs.resolve(),  # a cluster's workers start elsewhere
        progress=not args.no_progress,
    )


def controllers(args: argparse.Namespace) -> list[Controller] | None:
    """``--controllers`` as a list (None: the protocol's)."""
    if not args.controllers:
        return None
    from thrustwalk.experiments.protocol import CONTROLLERS  # noqa: PLC0415

    text: str = args.controllers
    names = [c.strip() for c in text.split(",") if c.strip()]
    chosen = [c for c in CONTROLLERS if c in names]
    bad = sorted(set(names) - set(chosen))
    if bad:
        raise SystemExit(f"eval: unknown controllers {bad} ({', '.join(CONTROLLERS)})")
    return chosen


def emit(result: EvalResult, args: argparse.Namespace) -> int:
    """Write ``OUT/<eval>.json``, print (JSON or a table); 0 unless a controller failed."""
    from thrustwalk.experiments.common import write_result  # noqa: PLC0415
    from thrustwalk.experiments.results import encode  # noqa: PLC0415
    from thrustwalk.experiments.tables import text_summary  # noqa: PLC0415

    path = write_result(result, args.out)
    if args.json:
        print(json.dumps(json.loads(encode(result))))
    else:
        print(text_summary(result))
        print(f"wrote {path}")
    if not result.ok():
        print(f"eval {result.eval}: some controllers failed (see above)", file=sys.stderr)
    return 0 if result.ok() else 1

"""``thrustwalk run SCENARIO``: one headless lockstep episode of the real stack."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from shared.config import CONFIGS_DIR, ConfigError
from thrustwalk.episode import EpisodeError, EpisodeSpec, run_episode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``run SCENARIO [--controller] [--duration] [--seed] [--set] [--record] [--json]``."""
    parser.add_argument("scenario", help="configs/scenarios/NAME.yaml")
    parser.add_argument("--controller", choices=("none", "nominal", "crd"), default="nominal")
    parser.add_argument("--duration", type=float, default=None, help="seconds of sim time")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument(
        "--record", type=Path, default=None, help="write every message to FILE.mcap"
    )
    parser.add_argument("--configs", type=Path, default=CONFIGS_DIR)
    parser.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    parser.add_argument("--quiet", action="store_true", help="do not show the services' logs")


def run(args: argparse.Namespace) -> int:
    """Run the episode; print metrics; exit 1 when it could not run."""
    spec = EpisodeSpec(
        scenario=args.scenario,
        controller=args.controller,
        seed=args.seed,
        duration_s=args.duration,
        overrides=tuple(args.overrides),
        record=args.record.resolve() if args.record else None,
        configs_dir=args.configs,
    )
    try:
        result = run_episode(spec, log_out=None if (args.quiet or args.json) else sys.stderr)
    except (EpisodeError, ConfigError) as err:
        print(f"run: {err}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(result.metrics))
    else:
        for key, value in result.metrics.items():
            print(f"{key:<20} {value}")
    return 0

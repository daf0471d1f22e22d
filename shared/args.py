"""Arguments every command and service shares: which configs, which overrides (one place)."""

from __future__ import annotations

import argparse
import logging
import os
from pathlib import Path

from shared.config import CONFIGS_DIR, StackConfig, load_stack


def add_config_args(parser: argparse.ArgumentParser) -> None:
    """``--configs DIR``, ``--stack FILE``, ``--scenario NAME``, ``--set KEY=VALUE`` (repeatable)."""
    parser.add_argument("--configs", type=Path, default=CONFIGS_DIR, help="configs directory")
    parser.add_argument("--stack", default="stack.yaml", help="stack file inside --configs")
    parser.add_argument(
        "--scenario", default=None, help="scenario name (configs/scenarios/NAME.yaml)"
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config field; VALUE is YAML (e.g. --set sim.domain.mass_scale=1.1)",
    )
    parser.add_argument("--log-level", default="INFO", help="logging level")


def config_args(args: argparse.Namespace) -> list[str]:
    """The same config arguments as a list, to hand to a child process."""
    out = ["--configs", str(args.configs), "--stack", args.stack, "--log-level", args.log_level]
    if args.scenario is not None:
        out += ["--scenario", args.scenario]
    for text in args.overrides:
        out += ["--set", text]
    return out


#: Overrides from the environment, ``;``-separated, applied before ``--set`` (containers use it).
ENV_OVERRIDES = "THRUSTWALK_SET"


def env_overrides() -> list[str]:
    """The ``THRUSTWALK_SET`` overrides (empty when unset)."""
    return [s.strip() for s in os.environ.get(ENV_OVERRIDES, "").split(";") if s.strip()]


def load_from_args(args: argparse.Namespace) -> StackConfig:
    """Load the stack config the arguments (and ``THRUSTWALK_SET``) name."""
    return load_stack(
        [*env_overrides(), *args.overrides],
        configs_dir=args.configs,
        stack_file=args.stack,
        scenario=args.scenario,
    )


def setup_logging(level: str, name: str) -> None:
    """One log format for every process: ``LEVEL name: message``."""
    logging.basicConfig(level=level.upper(), format=f"%(levelname)s {name}: %(message)s")

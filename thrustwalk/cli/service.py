"""``thrustwalk service NAME [config args]``: run one process of the stack in the foreground.

What ``up`` starts per process and what each compose container runs.
"""

from __future__ import annotations

import argparse
import runpy
import sys

from shared.launcher import module_for


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``service NAME`` then the service's own config arguments, passed through."""
    parser.add_argument("name", help="router, sim, gait, mpc, crd, recorder, dashboard, ...")
    parser.add_argument("rest", nargs=argparse.REMAINDER, help="--configs/--set/... for it")


def run(args: argparse.Namespace) -> int:
    """Replace argv and run the service module as ``__main__`` (it exits with its code)."""
    module = module_for(args.name)
    sys.argv = [f"thrustwalk-{args.name}", *args.rest]
    runpy.run_module(module, run_name="__main__", alter_sys=True)
    return 0

"""``thrustwalk eval KIND ...``: the evaluations of DESIGN.md, one sub-subcommand each.

To add one, write a module with ``add_arguments(parser)`` and ``run(args) -> int`` (import
heavy libraries inside ``run``) and add one line to :data:`EVALS`.
"""

from __future__ import annotations

import argparse
import importlib

#: Evaluation name -> (module, help). E1 first; push, sweep, cat, trot, transfer to follow.
EVALS: dict[str, tuple[str, str]] = {
    "offline": ("shared.cli.eval_offline", "E1: ω̇ RMSE on held-out episodes, nominal vs CRD"),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """One sub-parser per evaluation."""
    sub = parser.add_subparsers(dest="eval_kind", required=True, metavar="KIND")
    for name, (module, help_text) in EVALS.items():
        mod = importlib.import_module(module)
        p = sub.add_parser(name, help=help_text, description=help_text)
        mod.add_arguments(p)
        p.set_defaults(_eval_module=mod)


def run(args: argparse.Namespace) -> int:
    """Dispatch to the chosen evaluation."""
    code: int = args._eval_module.run(args)
    return code

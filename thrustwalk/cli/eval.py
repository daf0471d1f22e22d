"""``thrustwalk eval KIND ...``: the evaluations of DESIGN.md, one sub-subcommand each.

To add one, write a module with ``add_arguments(parser)`` and ``run(args) -> int`` (import
heavy libraries inside ``run``) and add one line to :data:`EVALS`.
"""

from __future__ import annotations

import argparse
import importlib

#: Evaluation name -> (module, help), in DESIGN.md's order; ``all`` runs the evaluations
#: (thrustwalk/experiments/suite.py ``SUITE``), never the diagnostics and checks after it.
EVALS: dict[str, tuple[str, str]] = {
    "offline": ("thrustwalk.cli.eval_offline", "E1: ω̇ RMSE on held-out episodes, nominal vs CRD"),
    "push": (
        "thrustwalk.cli.eval_push",
        "E2: the paper's 15 N push while trotting, per controller",
    ),
    "sweep": ("thrustwalk.cli.eval_sweep", "push recovery success over force x direction x seed"),
    "cat": ("thrustwalk.cli.eval_cat", "E3: 1.5 Hz cat gait, roll RMSE per controller"),
    "trot": (
        "thrustwalk.cli.eval_trot",
        "E4: normal trot, roll RMSE and mean thrust per controller",
    ),
    "transfer": (
        "thrustwalk.cli.eval_transfer",
        "E5: hardware stand-in, CRD before/after fine-tuning",
    ),
    "live-push": (
        "thrustwalk.cli.eval_live_push",
        "the realtime stack pushed like the sweep: live success rate beside the lockstep one",
    ),
    "all": ("thrustwalk.cli.eval_all", "every eval; writes OUT/README.md (docs/results)"),
    # Diagnostics behind docs/decisions.md, run by hand.
    "sweep-paired": (
        "thrustwalk.cli.eval_sweep_paired",
        "diagnostic: two sweeps trial for trial, discordant counts and sign-test p",
    ),
    "sweep-subgrids": (
        "thrustwalk.cli.eval_sweep_subgrids",
        "diagnostic: the sweep checks on the 5-onset grids inside a many-onset sweep",
    ),
    "tumble": (
        "thrustwalk.cli.eval_tumble",
        "diagnostic: true prop roll authority against the thrust models in fore-aft tumbles",
    ),
    "residual-memory": (
        "thrustwalk.cli.eval_residual_memory",
        "diagnostic: the CRD target's autocorrelation and τ on a data directory",
    ),
    "feature-range": (
        "thrustwalk.cli.eval_feature_range",
        "diagnostic: a checkpoint's training feature z-scores and trust region",
    ),
    "estop": (
        "thrustwalk.cli.eval_estop",
        "the e-stop at N phases of the trot: stops on its legs, then trots again",
    ),
    "kill": (
        "thrustwalk.cli.eval_kill",
        "SIGKILL each process under up: rejoin time, the robot standing, nothing left after up",
    ),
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

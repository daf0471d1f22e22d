"""``thrustwalk``: one entry point; each subcommand lives in its own module."""

from __future__ import annotations

import argparse
import importlib
import re
import sys

#: Subcommand name -> module with ``add_arguments(parser)`` and ``run(args) -> int``.
COMMANDS: dict[str, tuple[str, str]] = {
    "up": ("thrustwalk.cli.up", "start the router and every service of the stack"),
    "status": ("thrustwalk.cli.status", "list services alive or not, with their rates"),
    "bench": ("thrustwalk.cli.bench", "measure transport and control-loop costs"),
    "run": ("thrustwalk.cli.run", "run one headless lockstep episode of the real stack"),
    "service": ("thrustwalk.cli.service", "run one process of the stack in the foreground"),
    "replay": ("thrustwalk.cli.replay", "republish an MCAP recording on the bus with its timing"),
    "recover": ("thrustwalk.cli.recover", "rewrite a clean MCAP from one whose writer was killed"),
    "export": ("thrustwalk.cli.export", "convert an MCAP recording for rerun (--rerun OUT.rrd)"),
    "echo": ("thrustwalk.cli.echo", "print the messages on a key expression as they arrive"),
    "push": ("thrustwalk.cli.push", "push the robot (same as the dashboard's Push button)"),
    "estop": (
        "thrustwalk.cli.estop",
        "engage the e-stop (or --release it) and print what the plant reports",
    ),
    "collect": ("thrustwalk.cli.collect", "record randomized lockstep episodes for CRD training"),
    "train": ("thrustwalk.cli.train", "train the CRD network on recorded episodes"),
    "ensemble": ("thrustwalk.cli.ensemble", "bundle trained CRD checkpoints into one ensemble"),
    "eval": ("thrustwalk.cli.eval", "evaluations (offline: E1 ω̇ RMSE nominal vs CRD)"),
    "screenshot": ("thrustwalk.cli.screenshot", "take the README's picture of the live dashboard"),
    "arm": ("thrustwalk.cli.arm", "arm or disarm the thrusters (hardware plant)"),
    "calibrate": (
        "thrustwalk.cli.calibrate",
        "measure joint zero offsets and the ESC table (hardware)",
    ),
}


def build_parser() -> argparse.ArgumentParser:
    """The full parser (imports each subcommand module to add its arguments)."""
    parser = argparse.ArgumentParser(
        prog="thrustwalk",
        description="Thruster-assisted quadruped control stack (Raibert gait + thrust MPC + CRD).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        mod = importlib.import_module(module)
        p = sub.add_parser(name, help=help_text, description=help_text)
        mod.add_arguments(p)
        p.set_defaults(_module=mod)
    return parser


#: A comma-separated vector whose first component is negative ("-20,5,0"): argparse would take
#: it for an option, so it is attached to the option before it ("--force=-20,5,0").
_NEGATIVE_VECTOR = re.compile(r"^-(\d|\.\d)[^,\s]*(,[^,\s]*)+$")


def attach_negative_vectors(argv: list[str]) -> list[str]:
    """``--force -20,5,0`` -> ``--force=-20,5,0``, so vectors take negative components as typed."""
    out: list[str] = []
    for tok in argv:
        prev = out[-1] if out else ""
        if _NEGATIVE_VECTOR.match(tok) and prev.startswith("--") and "=" not in prev:
            out[-1] = f"{prev}={tok}"
        else:
            out.append(tok)
    return out


def main(argv: list[str] | None = None) -> int:
    """Parse and dispatch."""
    raw = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(attach_negative_vectors(raw))
    code: int = args._module.run(args)
    return code


if __name__ == "__main__":
    sys.exit(main())

"""``thrustwalk eval transfer [--json] [--out DIR] [--work DIR] [--model FILE]`` (E5).

On the "hardware stand-in" domain (configs/experiments/hardware_standin.yaml): collect there,
strip the contact labels, fine-tune the shipped CRD model with its contact head frozen, and
compare before/after: ω̇ RMSE on held-out stand-in episodes (``eval offline``) and the closed
loop cat-gait roll RMSE (thrustwalk/experiments/transfer.py). Collections and the fine-tuned model
go to ``--work`` (reused when present); ``OUT/transfer.json`` and a roll plot to ``--out``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from thrustwalk.cli.eval_common import add_common, emit, options

DEFAULT_WORK = Path("data/e5")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The common eval arguments, the work directory and the model to transfer."""
    add_common(parser, backend="stack")
    parser.add_argument("--work", type=Path, default=DEFAULT_WORK, help="collections + model")
    parser.add_argument("--model", type=Path, default=None, help="model to transfer")


def base_model(args: argparse.Namespace, configured: str | None) -> Path:
    """``--model``, else the protocol's ``base_model``, else ``crd.checkpoint``."""
    from shared.config import load_stack  # noqa: PLC0415
    from shared.crd_checkpoint import resolve_checkpoint_path  # noqa: PLC0415
    from thrustwalk.provenance import cwd_relative  # noqa: PLC0415

    if args.model is not None:
        return Path(args.model)
    text = configured or load_stack(list(args.overrides), configs_dir=args.configs).crd.checkpoint
    return cwd_relative(resolve_checkpoint_path(text, args.configs))


def run(args: argparse.Namespace) -> int:
    """Run E5, write, print; 1 when there is no model to transfer."""
    from thrustwalk.experiments.protocol import TransferProtocol, load_protocol  # noqa: PLC0415
    from thrustwalk.experiments.transfer import run_transfer  # noqa: PLC0415

    protocol = load_protocol(
        TransferProtocol, "transfer", tuple(args.protocol_overrides), args.configs
    )
    model = base_model(args, protocol.base_model)
    if not model.is_file():
        print(
            f"eval transfer: no CRD model at {model} to transfer: make one with thrustwalk collect + thrustwalk train",
            file=sys.stderr,
        )
        return 1
    try:
        result = run_transfer(protocol, options(args), args.work, model)
    except (RuntimeError, FileNotFoundError) as err:
        print(f"eval transfer: {err}", file=sys.stderr)
        return 1
    return emit(result, args)

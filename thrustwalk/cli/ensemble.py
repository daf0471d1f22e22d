"""``thrustwalk ensemble --data DIR --out FILE MEMBER [MEMBER ...]``.

Bundles trained checkpoints of one data set and split into one ensemble checkpoint
(services/crd/model.py: the mean of the members' contact-weighted forces), then measures it
as ``thrustwalk train`` measures a model: held-out test metrics on the members' test split, the
MPC calibration on their training split. DIR must hold the episodes the members were trained
on (checked by content hash). The result goes wherever a checkpoint goes (``crd.checkpoint``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from shared.args import add_config_args, load_from_args, setup_logging
from shared.config import ConfigError
from shared.crd_checkpoint import CheckpointError
from shared.crd_meta import as_document


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Members, data, output and the usual config arguments."""
    parser.add_argument("members", type=Path, nargs="+", help="trained checkpoints (.npz)")
    parser.add_argument("--data", type=Path, required=True, help="the members' training data")
    parser.add_argument("--out", type=Path, required=True, help="ensemble checkpoint to write")
    add_config_args(parser)


def run(args: argparse.Namespace) -> int:
    """Build, measure and write the ensemble; print its id, test metrics and calibration."""
    setup_logging(args.log_level, "ensemble")
    from shared.crd_checkpoint import save_checkpoint  # noqa: PLC0415
    from thrustwalk.learn.ensemble import build_ensemble  # noqa: PLC0415 (loads the robot model)

    try:
        cfg = load_from_args(args)
        ens = build_ensemble(args.members, args.data, cfg)
    except (ConfigError, CheckpointError, FileNotFoundError, ValueError) as err:
        print(f"ensemble: {err}", file=sys.stderr)
        return 1
    save_checkpoint(args.out, ens)
    doc = as_document(ens.meta)  # every part is there: build_ensemble measured it
    test, mpc = doc["test_metrics"], doc["mpc"]
    print(
        json.dumps(
            {
                "model_id": ens.model_id,
                "members": doc["member_ids"],
                "test": {k: test[k] for k in ("rmse_crd_rad_s2", "reduction_pct") if k in test},
                "mpc": {k: mpc[k] for k in ("trust_z", "residual_time_constant_s")},
                "out": str(args.out),
            }
        )
    )
    return 0

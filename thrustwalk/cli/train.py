"""``thrustwalk train --data DIR --out FILE [--init FILE --freeze-contact] [--seed S]``.

Trains the CRD network on the recordings in DIR (``thrustwalk collect`` makes them), split by
episode into train / validation / test, with early stopping on validation, and writes a
checkpoint (``.npz``) that records the config, feature layout version, data hash and split,
normalisation and held-out test metrics. ``--init FILE --freeze-contact`` fine-tunes a trained
model on data without contact labels with its contact head frozen (the paper's transfer).
torch is imported only when the command runs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from tqdm import tqdm

from shared.args import add_config_args, load_from_args, setup_logging
from shared.config import ConfigError
from shared.crd_checkpoint import CheckpointError
from shared.crd_meta import CheckpointMeta, as_document


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Data, output, optional init/freeze, seed, and the usual config arguments."""
    parser.add_argument("--data", type=Path, required=True, help="directory of *.mcap episodes")
    parser.add_argument("--out", type=Path, required=True, help="checkpoint to write (.npz)")
    parser.add_argument("--init", type=Path, default=None, help="start from this checkpoint")
    parser.add_argument(
        "--freeze-contact",
        action="store_true",
        help="freeze the contact head; train only L_GRF (data without contact labels)",
    )
    parser.add_argument("--seed", type=int, default=None, help="overrides crd.train.seed")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_config_args(parser)


def _summary(meta: CheckpointMeta) -> dict[str, Any]:
    """What ``train`` prints of the checkpoint it wrote (every part is there: it trained)."""
    doc = as_document(meta)
    test = doc["test_metrics"]
    keys = ("rmse_nominal_rad_s2", "rmse_crd_rad_s2", "reduction_pct", "contact_accuracy")
    return {
        "model_id": doc["model_id"],
        "data_hash": doc["data"]["hash"],
        "n_samples": doc["data"]["n_samples"],
        **doc["result"],
        "test": {k: test[k] for k in keys if k in test},
    }


def run(args: argparse.Namespace) -> int:
    """Train and print a summary; exit 1 on bad data or config."""
    setup_logging(args.log_level, "train")
    overrides = list(args.overrides)
    if args.seed is not None:
        overrides.append(f"crd.train.seed={args.seed}")
    args.overrides = overrides
    from thrustwalk.learn import train as fit  # noqa: PLC0415 (torch is imported only when training runs)

    try:
        cfg = load_from_args(args)
    except ConfigError as err:
        print(f"train: {err}", file=sys.stderr)
        return 1
    files = sorted(Path(args.data).glob("*.mcap")) if Path(args.data).is_dir() else []
    bar_data = tqdm(total=len(files), desc="dataset", unit="ep", file=sys.stderr)
    bar_train = tqdm(total=cfg.crd.train.max_epochs, desc="train", unit="epoch", file=sys.stderr)

    def on_epoch(row: dict[str, float]) -> None:
        bar_data.close()
        bar_train.update(1)
        bar_train.set_postfix(train=f"{row['train_total']:.4f}", val=f"{row['val_total']:.4f}")

    try:
        result = fit.fit(
            cfg,
            args.data,
            args.out,
            init=args.init,
            freeze_contact=args.freeze_contact,
            on_episode=lambda _name: bar_data.update(1),
            on_epoch=on_epoch,
        )
    except (FileNotFoundError, ValueError, CheckpointError) as err:
        bar_data.close()
        bar_train.close()
        print(f"\ntrain: {err}", file=sys.stderr)
        return 1
    bar_data.close()
    bar_train.close()
    summary = _summary(result.meta)
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"wrote {result.checkpoint}")
        for key, value in summary.items():
            print(f"{key:<16} {value}")
    return 0

"""Trains the feasibility network Psi on a dataset directory.

Example::

    python -m experiments.train_fcn --data data/banquet --out runs/fcn_small \
        [--model fcn_small|fcn_vgg16] [--batch_size 4 --lr 1e-3 --epochs 40 --patience 8 --seed 0]

Writes ``RUN_DIR/model.pt`` (best checkpoint), ``RUN_DIR/train_log.json`` and
``RUN_DIR/learning_curve.png``.
"""

from __future__ import annotations

import argparse
import json

from grop_drake.learning.config import TrainConfig, default_model_config
from grop_drake.learning.models import MODELS
from grop_drake.learning.train import train


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser."""
    d = TrainConfig()
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--data", required=True, help="dataset directory (manifest.json + shards)")
    p.add_argument("--out", required=True, help="run directory")
    p.add_argument("--model", default="fcn_small", choices=sorted(MODELS))
    p.add_argument("--width", type=int, default=None, help="model base width (default: "
                   "the model's default)")
    p.add_argument("--norm", default=None, choices=["batch", "group", "none"])
    p.add_argument("--no_coord_channels", action="store_true")
    p.add_argument("--batch_size", type=int, default=d.batch_size)
    p.add_argument("--lr", type=float, default=d.lr)
    p.add_argument("--weight_decay", type=float, default=d.weight_decay)
    p.add_argument("--epochs", type=int, default=d.epochs)
    p.add_argument("--patience", type=int, default=d.patience)
    p.add_argument("--seed", type=int, default=d.seed)
    p.add_argument("--val_fraction", type=float, default=d.val_fraction)
    p.add_argument("--test_fraction", type=float, default=d.test_fraction)
    p.add_argument("--dense_weight", type=float, default=d.dense_weight)
    p.add_argument("--outside_weight", type=float, default=d.outside_weight)
    p.add_argument("--no_flip_rows", action="store_true", help="disable the along-table flip")
    p.add_argument("--flip_cols", action="store_true", help="enable the across-table flip")
    p.add_argument("--num_threads", type=int, default=d.num_threads)
    p.add_argument("--max_train_seconds", type=float, default=None)
    p.add_argument("--no_progress", action="store_true")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    args = build_parser().parse_args(argv)
    overrides = {k: v for k, v in {"width": args.width, "norm": args.norm}.items()
                 if v is not None}
    if args.no_coord_channels:
        overrides["coord_channels"] = False
    model_config = default_model_config(args.model, **overrides)
    train_config = TrainConfig(
        batch_size=args.batch_size, lr=args.lr, weight_decay=args.weight_decay,
        epochs=args.epochs, patience=args.patience, seed=args.seed,
        val_fraction=args.val_fraction, test_fraction=args.test_fraction,
        dense_weight=args.dense_weight, outside_weight=args.outside_weight,
        flip_rows=not args.no_flip_rows, flip_cols=args.flip_cols,
        num_threads=args.num_threads, max_train_seconds=args.max_train_seconds)
    result = train(args.data, args.out, model_config, train_config,
                   progress=not args.no_progress)
    summary = {k: result.log[k] for k in ("best_epoch", "best_val_loss", "test_loss",
                                          "test_mae", "elapsed_s", "stopped", "num_params")}
    summary["checkpoint"] = str(result.checkpoint)
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

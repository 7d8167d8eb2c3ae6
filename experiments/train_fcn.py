"""Trains the feasibility network Psi on a dataset directory.

Example::

    python -m experiments.train_fcn --data data/banquet --out runs/fcn_small \
        [--model fcn_small|fcn_vgg16] [--batch_size 4 --lr 1e-3 --epochs 40 --patience 8 --seed 0]

Writes ``RUN_DIR/model.pt`` (best checkpoint), ``RUN_DIR/train_log.json`` and
``RUN_DIR/learning_curve.png``.
"""

from __future__ import annotations

import json

from grop_drake.cli import (
    ArgumentParser,
    add_output_arguments,
    add_quiet_argument,
    claim_output,
    non_negative_float,
    positive_float,
    positive_int,
    run_main,
    seed_int,
)
from grop_drake.learning.config import TrainConfig, default_model_config
from grop_drake.learning.models import MODELS


def build_parser() -> ArgumentParser:
    """The command-line parser."""
    d = TrainConfig()
    p = ArgumentParser("python -m experiments.train_fcn", __doc__)
    p.add_argument("--data", required=True, help="dataset directory (manifest.json + shards)")
    add_output_arguments(p, help_out="run directory (a new or empty one)", resume=False)
    p.add_argument("--model", default="fcn_small", choices=sorted(MODELS))
    p.add_argument("--width", type=positive_int, default=None, help="model base width (default: "
                   "the model's default)")
    p.add_argument("--norm", default=None, choices=["batch", "group", "none"])
    p.add_argument("--no_coord_channels", action="store_true")
    p.add_argument("--batch_size", type=positive_int, default=d.batch_size)
    p.add_argument("--lr", type=positive_float, default=d.lr)
    p.add_argument("--weight_decay", type=non_negative_float, default=d.weight_decay)
    p.add_argument("--epochs", type=positive_int, default=d.epochs,
                   help="training epochs (at least 1: an untrained model is not written)")
    p.add_argument("--patience", type=positive_int, default=d.patience)
    p.add_argument("--seed", type=seed_int, default=d.seed)
    p.add_argument("--val_fraction", type=non_negative_float, default=d.val_fraction)
    p.add_argument("--test_fraction", type=non_negative_float, default=d.test_fraction)
    p.add_argument("--dense_weight", type=non_negative_float, default=d.dense_weight)
    p.add_argument("--outside_weight", type=non_negative_float, default=d.outside_weight)
    p.add_argument("--no_flip_rows", action="store_true", help="disable the along-table flip")
    p.add_argument("--flip_cols", action="store_true", help="enable the across-table flip")
    p.add_argument("--num_threads", type=positive_int, default=d.num_threads)
    p.add_argument("--max_train_seconds", type=positive_float, default=None)
    add_quiet_argument(p)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    args = build_parser().parse_args(argv)
    return run_main(lambda: _run(args))


def _run(args) -> int:
    from grop_drake.dataset.store import load_dataset
    from grop_drake.learning.train import train

    overrides = {k: v for k, v in {"width": args.width, "norm": args.norm}.items()
                 if v is not None}
    if args.no_coord_channels:
        overrides["coord_channels"] = False
    model_config = default_model_config(args.model, **overrides)
    try:
        train_config = TrainConfig(
            batch_size=args.batch_size, lr=args.lr, weight_decay=args.weight_decay,
            epochs=args.epochs, patience=args.patience, seed=args.seed,
            val_fraction=args.val_fraction, test_fraction=args.test_fraction,
            dense_weight=args.dense_weight, outside_weight=args.outside_weight,
            flip_rows=not args.no_flip_rows, flip_cols=args.flip_cols,
            num_threads=args.num_threads, max_train_seconds=args.max_train_seconds)
    except ValueError as e:
        from grop_drake.cli import UserError

        raise UserError(str(e)) from e
    dataset = load_dataset(args.data)  # verified before anything is written
    out = claim_output(args.out, args)
    result = train(dataset, out, model_config, train_config, progress=not args.quiet)
    summary = {k: result.log[k] for k in ("best_epoch", "best_val_loss", "test_loss",
                                          "test_mae", "elapsed_s", "stopped", "num_params")}
    summary["checkpoint"] = str(result.checkpoint)
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

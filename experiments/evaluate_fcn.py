"""Evaluates a trained Psi checkpoint on its held-out test environments.

Example::

    python -m experiments.evaluate_fcn --checkpoint runs/fcn_small/model.pt \
        --data data/banquet --out runs/fcn_small/eval [--mc_data data/banquet_mc]

Writes ``metrics.json`` (``mae_labels``, ``brier_labels``, ``mae_mc``, ``brier_mc``,
``ece_mc``, ``fea_t_mae`` [+ per side], ``inference_ms``, ...), ``fea_t.json``,
``reliability.png`` and ``examples/*.png``. Without ``--mc_data`` the ``*_mc`` metrics are
null (and ``mc_note`` says so).
"""

from __future__ import annotations

import argparse
import json

from grop_drake.learning.evaluate import evaluate


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--data", required=True, help="the training dataset directory")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--mc_data", default=None,
                   help="many-trial ground-truth dataset of the same tasks")
    p.add_argument("--side_split_y", type=float, default=0.0,
                   help="world y of the table's long axis (splits south/north)")
    p.add_argument("--n_samples", type=int, default=64, help="N of Eq. 4")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--num_examples", type=int, default=6)
    p.add_argument("--no_progress", action="store_true")
    p.add_argument("--all_envs", action="store_true",
                   help="--data is a held-out dataset (another --seed): use all its environments")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    args = build_parser().parse_args(argv)
    metrics = evaluate(args.checkpoint, args.data, args.out, mc_data=args.mc_data,
                       environments="all" if args.all_envs else "test",
                       side_split_y=args.side_split_y, n_samples=args.n_samples,
                       seed=args.seed, num_examples=args.num_examples,
                       progress=not args.no_progress)
    if args.mc_data is None:
        print("note: no --mc_data given; mae_mc, brier_mc, ece_mc and fea_t_mae_mc are null")
    print(json.dumps(metrics, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

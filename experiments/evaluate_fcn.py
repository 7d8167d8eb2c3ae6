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

import json

from grop_drake.cli import (
    ArgumentParser,
    add_output_arguments,
    add_quiet_argument,
    claim_output,
    non_negative_int,
    positive_int,
    run_main,
    seed_int,
)


def build_parser() -> ArgumentParser:
    """The command-line parser."""
    p = ArgumentParser("python -m experiments.evaluate_fcn", __doc__)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--data", required=True, help="the training dataset directory")
    add_output_arguments(p, help_out="output directory (a new or empty one)", resume=False)
    p.add_argument("--mc_data", default=None,
                   help="many-trial ground-truth dataset of the same tasks")
    p.add_argument("--n_samples", type=positive_int, default=64, help="N of Eq. 4")
    p.add_argument("--seed", type=seed_int, default=0)
    p.add_argument("--num_examples", type=non_negative_int, default=6)
    p.add_argument("--all_envs", action="store_true",
                   help="--data is a held-out dataset (another --seed): use all its environments")
    add_quiet_argument(p)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    args = build_parser().parse_args(argv)
    return run_main(lambda: _run(args))


def _run(args) -> int:
    from grop_drake.cli import UserError
    from grop_drake.dataset.store import load_dataset
    from grop_drake.learning.checkpoint import CheckpointRef
    from grop_drake.learning.evaluate import evaluate

    checkpoint = CheckpointRef.from_path(args.checkpoint)
    for data in (args.data, args.mc_data):
        if data is not None:
            load_dataset(data)  # verified before anything is written
    out = claim_output(args.out, args)
    try:
        metrics = evaluate(checkpoint.load(), args.data, out, mc_data=args.mc_data,
                           environments="all" if args.all_envs else "test",
                           n_samples=args.n_samples, seed=args.seed,
                           num_examples=args.num_examples, progress=not args.quiet)
    except ValueError as e:
        raise UserError(str(e)) from e
    if args.mc_data is None:
        print("note: no --mc_data given; mae_mc, brier_mc, ece_mc and fea_t_mae_mc are null")
    print(json.dumps(metrics, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""How Ψ's accuracy grows with the amount of data (beyond the paper).

Trains one model per training dataset (e.g. 100 / 300 / 1,000 tasks, 5 or 20 trials per cell)
with the same configuration and seed, and evaluates every model on the same held-out dataset
(environments collected with another ``--seed``) against its labels and against a dense
Monte-Carlo ground truth of the same tasks::

    python -m experiments.fcn_data_scaling --train data/train_n100 data/train_n300 \\
        --eval data/eval_s1000 --mc data/eval_s1000_mc --out runs/scaling

Writes ``results.json`` (one entry per training set: tasks, trials per cell, training
seconds, best epoch and the held-out metrics) and ``results.md``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from grop_drake.cli import (
    ArgumentParser,
    add_output_arguments,
    claim_output,
    positive_int,
    run_main,
    seed_int,
)
from grop_drake.errors import UserError
from grop_drake.fileio import write_json, write_text


def build_parser() -> ArgumentParser:
    from grop_drake.learning.models import MODELS

    parser = ArgumentParser("python -m experiments.fcn_data_scaling", __doc__)
    parser.add_argument("--train", nargs="+", required=True, help="training dataset dirs")
    parser.add_argument("--eval", required=True, help="held-out dataset (another --seed)")
    parser.add_argument("--mc", default=None, help="dense ground truth of the --eval tasks")
    add_output_arguments(parser, help_out="output folder (a new or empty one)", resume=False)
    parser.add_argument("--model", default="fcn_small", choices=sorted(MODELS))
    parser.add_argument("--seed", type=seed_int, default=0)
    parser.add_argument("--epochs", type=positive_int, default=40)
    return parser


def run_names(datasets: list[str]) -> dict[str, str]:
    """A distinct run-folder name per training dataset: its folder name, with as many parent
    folders as it takes to tell two apart (``a/ds4``, ``b/ds4`` -> ``a_ds4``, ``b_ds4``).

    Raises:
        UserError: a dataset is given twice.
    """
    resolved = [Path(d).resolve() for d in datasets]
    if len(set(resolved)) != len(resolved):
        twice = sorted({str(d) for d, r in zip(datasets, resolved, strict=True)
                        if resolved.count(r) > 1})
        raise UserError(f"--train names a dataset twice: {twice}")
    def suffix(path: Path, depth: int) -> str:
        return "_".join(path.parts[-depth:]).lstrip("/_") or "root"

    names = []
    for r in resolved:  # the shortest suffix no other dataset shares
        depth = next(d for d in range(1, len(r.parts) + 1)
                     if all(suffix(o, d) != suffix(r, d) for o in resolved if o != r))
        names.append(suffix(r, depth))
    if len(set(names)) != len(names):  # e.g. "a_b" beside "a/b": number them
        names = [f"{i}_{n}" for i, n in enumerate(names)]
    return dict(zip(datasets, names, strict=True))


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return run_main(lambda: _run(args))


def _run(args) -> int:
    import numpy as np

    from grop_drake.dataset.store import load_dataset
    from grop_drake.learning.config import TrainConfig, default_model_config
    from grop_drake.learning.evaluate import evaluate
    from grop_drake.learning.train import train

    datasets = {data: load_dataset(data) for data in args.train}  # verified up front
    for data in (args.eval, args.mc):
        if data is not None:
            load_dataset(data)
    names = run_names(args.train)
    out = claim_output(args.out, args)
    rows = []
    for data, dataset in datasets.items():
        name = names[data]
        arrays = dataset.stacked()
        run = out / name
        start = time.perf_counter()
        result = train(dataset, run, default_model_config(args.model),
                       TrainConfig(seed=args.seed, epochs=args.epochs), progress=False)
        seconds = time.perf_counter() - start
        metrics = evaluate(result.checkpoint, args.eval, run / "eval", mc_data=args.mc,
                           environments="all", progress=False)
        rows.append({"dataset": name,
                     "tasks": len(arrays["label"]),
                     "trials_per_cell": int(np.median(arrays["trials"])),
                     "train_s": round(seconds, 1),
                     "best_epoch": result.best_epoch, "checkpoint": str(result.checkpoint),
                     **{k: metrics.get(k) for k in ("mae_labels", "mae_mc", "brier_mc",
                                                    "ece_mc", "fea_t_mae", "fea_t_mae_mc")}})
        print(json.dumps(rows[-1]))
    write_json(out / "results.json", {"model": args.model, "eval": args.eval, "mc": args.mc,
                                      "runs": rows})
    keys = ["dataset", "tasks", "trials_per_cell", "train_s", "best_epoch", "mae_labels",
            "mae_mc", "brier_mc", "ece_mc", "fea_t_mae", "fea_t_mae_mc"]
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        lines.append("| " + " | ".join(
            f"{r[k]:.4f}" if isinstance(r[k], float) and k not in ("train_s",) else str(r[k])
            for k in keys) + " |")
    write_text(out / "results.md", "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmarks the feasibility networks: parameters and batch-1 inference time on the CPU.

Example::

    python -m experiments.bench_fcn [--models fcn_small fcn_vgg16] [--data DIR --epochs 2]
        [--json]

Prints, per model, the parameter count and the median batch-1 (1x3x32x64) forward time after
warm-up on 1 thread and on torch's default threads; with ``--data``, also trains it briefly
and prints the training time.
"""

from __future__ import annotations

import json
import tempfile

import numpy as np
import torch

from grop_drake.cli import ArgumentParser, positive_int, run_main
from grop_drake.learning.config import TrainConfig, default_model_config
from grop_drake.learning.evaluate import benchmark_inference
from grop_drake.learning.models import MODELS, build_model, count_parameters
from grop_drake.learning.train import train


def build_parser() -> ArgumentParser:
    """The command-line parser."""
    p = ArgumentParser("python -m experiments.bench_fcn", __doc__)
    p.add_argument("--models", nargs="+", default=sorted(MODELS), choices=sorted(MODELS))
    p.add_argument("--height", type=positive_int, default=32)
    p.add_argument("--width", type=positive_int, default=64)
    p.add_argument("--runs", type=positive_int, default=100)
    p.add_argument("--warmup", type=positive_int, default=20)
    p.add_argument("--data", default=None, help="dataset directory: also time a short training")
    p.add_argument("--epochs", type=positive_int, default=2, help="epochs of the short training")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    args = build_parser().parse_args(argv)
    return run_main(lambda: _run(args))


def _run(args) -> int:
    image = np.random.default_rng(0).integers(0, 256, (args.height, args.width, 3),
                                              dtype=np.uint8)
    results: dict[str, dict] = {}
    for name in args.models:
        cfg = default_model_config(name, input_height=args.height, input_width=args.width)
        torch.manual_seed(0)
        model = build_model(cfg).eval()
        big = count_parameters(model) > 10_000_000
        runs = max(args.runs // 10, 5) if big else args.runs
        r = {"params": count_parameters(model),
             "inference_ms_1thread": benchmark_inference(model, image, threads=1,
                                                         warmup=args.warmup, runs=runs),
             "inference_ms_default": benchmark_inference(model, image, threads=None,
                                                         warmup=args.warmup, runs=runs),
             "default_threads": torch.get_num_threads()}
        if args.data is not None:
            with tempfile.TemporaryDirectory() as tmp:
                res = train(args.data, tmp, cfg,
                            TrainConfig(epochs=args.epochs, patience=args.epochs + 1),
                            progress=not args.json)
            r.update(train_s=res.log["elapsed_s"], train_epochs=len(res.history),
                     train_tasks=res.log["num_tasks"]["train"],
                     best_val_loss=res.log["best_val_loss"])
        results[name] = r
        if not args.json:
            line = (f"{name:10s} params={r['params']:>11,d}  "
                    f"inference 1 thread={r['inference_ms_1thread']:.3f} ms  "
                    f"{r['default_threads']} threads={r['inference_ms_default']:.3f} ms")
            if "train_s" in r:
                line += f"  train {r['train_epochs']} epochs={r['train_s']:.1f} s"
            print(line, flush=True)
    if args.json:
        print(json.dumps({"torch": str(torch.__version__), "models": results}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

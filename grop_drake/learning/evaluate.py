"""Evaluation of a trained Psi on its held-out test environments.

Metrics (``metrics.json``):

* ``mae_labels`` / ``brier_labels``: mean |p - label| and mean (p - label)^2 over the labelled
  cells of the test tasks (the labels are success rates of N trials, so they include Binomial
  noise: the Brier score has a floor of about mean p(1-p)/N).
* ``mae_mc`` / ``brier_mc`` / ``ece_mc``: the same against a dense many-trial ("Monte-Carlo")
  ground truth of the same tasks (``mc_data``, matched by ``(env_index, task_index)``), and the
  10-bin expected calibration error ``sum_b n_b/n |mean p_b - mean t_b|``. ``null`` without
  ``mc_data``. ``ece_labels`` is the ECE against the labels.
* ``fea_t_mae`` (and ``_south`` / ``_north``): mean |Fea^t(pred) - Fea^t(true)| over the test
  tasks and both sides of the table, where each side's location ``l'`` is its label cells
  (world y below / at-or-above the long axis of the task's table, read from its stored
  environment), Fea^t is Eq. 4 with ``n_samples`` samples and the *same* seeded generator
  for the predicted and the true heatmap, and the true heatmap is
  the label grid (``fea_t_mae_mc``: the Monte-Carlo grid). ``fea_t_expected_mae`` uses the
  exact expectation instead of samples.
* ``inference_ms``: median batch-1 forward time after warm-up on 1 thread
  (``inference_ms_threads`` on the default threads).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from grop_drake.dataset.store import TRAINING_KEYS, load_dataset
from grop_drake.feasibility.heatmap import Heatmap, fea_t, fea_t_expected, side_candidates
from grop_drake.feasibility.image_geometry import LabelGrid, TopDownImageGeometry
from grop_drake.fileio import json_safe, save_figure, write_json
from grop_drake.learning.checkpoint import load_checkpoint
from grop_drake.learning.data import grid_shifts, infer_geometry, select
from grop_drake.learning.models import FeasibilityNet
from grop_drake.learning.train import predict_cells

__all__ = ["benchmark_inference", "evaluate", "expected_calibration_error",
           "reliability_bins"]

SIDES = ("south", "north")


def reliability_bins(pred: np.ndarray, true: np.ndarray, bins: int = 10) -> dict[str, list]:
    """Per-bin count, mean prediction and mean truth over ``bins`` equal-width bins of [0, 1]."""
    pred = np.asarray(pred, dtype=float).ravel()
    true = np.asarray(true, dtype=float).ravel()
    which = np.minimum((pred * bins).astype(int), bins - 1)
    count = np.bincount(which, minlength=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_pred = np.bincount(which, pred, bins) / count
        mean_true = np.bincount(which, true, bins) / count
    return {"edges": np.linspace(0, 1, bins + 1).tolist(), "count": count.tolist(),
            "mean_pred": mean_pred.tolist(), "mean_true": mean_true.tolist()}


def expected_calibration_error(pred: np.ndarray, true: np.ndarray, bins: int = 10) -> float:
    """ECE = sum_b (n_b / n) |mean pred_b - mean true_b| (soft truths allowed)."""
    r = reliability_bins(pred, true, bins)
    n = max(sum(r["count"]), 1)
    return float(sum(c / n * abs(p - t) for c, p, t in
                     zip(r["count"], r["mean_pred"], r["mean_true"], strict=True) if c > 0))


def benchmark_inference(model: FeasibilityNet, image: np.ndarray, *, threads: int | None = 1,
                        warmup: int = 20, runs: int = 100) -> float:
    """Median wall time (ms) of one batch-1 forward pass after ``warmup`` passes.

    Args:
        model: The model (put in eval mode; its mode is restored).
        image: One raw (H, W, 3|4) image.
        threads: torch threads during the measurement (None: leave as is); restored after.
        warmup: Untimed passes first.
        runs: Timed passes.
    """
    old = torch.get_num_threads()
    was_training = model.training
    x = torch.as_tensor(np.ascontiguousarray(image))[None]
    try:
        if threads is not None:
            torch.set_num_threads(threads)
        model.eval()
        times = []
        with torch.inference_mode():
            for _ in range(warmup):
                model(x)
            for _ in range(runs):
                t0 = time.perf_counter()
                model(x)
                times.append(time.perf_counter() - t0)
    finally:
        torch.set_num_threads(old)
        model.train(was_training)
    return float(np.median(times) * 1e3)


def _table_split_y(environment_json: str) -> float:
    """World y of the long axis of the task's table (the split between its two sides)."""
    return float(json.loads(str(environment_json))["table"]["center"][1])


def _fea_t_table(dense: np.ndarray, grids: dict[str, np.ndarray], arrays: dict[str, np.ndarray],
                 geometry: TopDownImageGeometry, grid: LabelGrid, shifts: np.ndarray,
                 n_samples: int, seed: int, has: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    rows = []
    for i in range(len(dense)):
        side_split_y = _table_split_y(arrays["environment_json"][i])
        target = arrays["target"][i]
        task = int(arrays["task_index"][i])
        env = int(arrays["env_index"][i])
        pred = Heatmap(dense[i], geometry, target)
        # A label grid collected with sub-cell shifts is centred on target + shift: its
        # lookups must interpolate between the cells where the trials ran.
        grid_centre = np.asarray(target, dtype=float).copy()
        grid_centre[:2] += shifts[i]
        truths = {k: Heatmap.from_label_grid(g[i], grid, geometry, grid_centre)
                  for k, g in grids.items() if has[k][i]}
        for s, side in enumerate(SIDES):
            cands = side_candidates(arrays["cell_xy"][i], side, side_split_y)
            if len(cands) == 0:
                continue
            row: dict[str, Any] = {"env_index": env, "task_index": task, "side": side,
                                   "num_candidates": len(cands)}
            for name, h in {"pred": pred, **truths}.items():
                rng = np.random.default_rng([seed, env, task, s])  # same stream: pred, true
                row[f"fea_t_{name}"] = fea_t(h, cands, n_samples, rng)
                row[f"fea_t_expected_{name}"] = fea_t_expected(h, cands)
            rows.append(row)
    return rows


def _mae(rows: list[dict[str, Any]], key: str, truth: str, side: str | None = None) -> float:
    vals = [abs(r[f"{key}_pred"] - r[f"{key}_{truth}"]) for r in rows
            if f"{key}_{truth}" in r and (side is None or r["side"] == side)]
    return float(np.mean(vals)) if vals else float("nan")


def _display(a: np.ndarray) -> np.ndarray:
    """[v, u] -> [u, v]: world x (the table axis) horizontal, world y vertical."""
    return np.swapaxes(a, 0, 1)


def _plot_reliability(bins: dict[str, list], title: str, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.2, 4.6), dpi=120)
    ax, axh = fig.subplots(2, 1, gridspec_kw={"height_ratios": [3, 1]}, sharex=True)
    edges = np.array(bins["edges"])
    centers = (edges[:-1] + edges[1:]) / 2
    mt = np.array(bins["mean_true"], dtype=float)
    mp = np.array(bins["mean_pred"], dtype=float)
    ok = np.array(bins["count"]) > 0
    ax.bar(centers[ok], mt[ok], width=edges[1] - edges[0], edgecolor="k", alpha=0.7,
           label="mean truth")
    ax.plot(mp[ok], mt[ok], "o-", color="C3", ms=3, label="(mean pred, mean truth)")
    ax.plot([0, 1], [0, 1], "k--", lw=0.8, label="perfect")
    ax.set_ylabel("observed success rate")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    axh.bar(centers, bins["count"], width=edges[1] - edges[0], edgecolor="k", color="gray")
    axh.set_yscale("symlog")
    axh.set_xlabel("predicted feasibility")
    axh.set_ylabel("cells")
    fig.tight_layout()
    save_figure(fig, path)


def _plot_example(image: np.ndarray, dense: np.ndarray, truths: dict[str, np.ndarray],
                  geometry: TopDownImageGeometry, grid: LabelGrid, shift: np.ndarray,
                  title: str, path: Path) -> None:
    from matplotlib.figure import Figure

    h, w = geometry.height, geometry.width
    s = geometry.meters_per_pixel
    # Grid extent in pixel units: cells span +-pitch/2 around their centres (the grid's centre
    # is the image centre moved by the sample's shift [dx, dy]).
    gv = grid.rows * grid.pitch_along / s / 2
    gu = grid.cols * grid.pitch_across / s / 2
    cv, cu = h / 2 + shift[0] / s, w / 2 + shift[1] / s
    panels = [("image IM^y", image, (0, h, 0, w)), ("predicted h^y", dense, (0, h, 0, w))]
    panels += [(f"true ({k})", v, (cv - gv, cv + gv, cu - gu, cu + gu))
               for k, v in truths.items()]
    fig = Figure(figsize=(2.0 * len(panels) + 0.8, 3.6), dpi=120)
    axes = fig.subplots(1, len(panels))
    im = None
    for ax, (name, a, extent) in zip(axes, panels, strict=True):
        kw = {} if a.ndim == 3 else {"cmap": "viridis", "vmin": 0.0, "vmax": 1.0}
        im_ = ax.imshow(_display(a), origin="lower", extent=extent, interpolation="nearest", **kw)
        if a.ndim == 2:
            im = im_
        ax.plot([h / 2], [w / 2], "w+", ms=8)
        ax.set_xlim(0, h)
        ax.set_ylim(0, w)
        ax.set_title(name, fontsize=8)
        ax.set_xlabel("v (world x, along table)", fontsize=7)
        ax.tick_params(labelsize=6)
    axes[0].set_ylabel("u (world y, across table)", fontsize=7)
    if im is not None:
        fig.colorbar(im, ax=list(axes), shrink=0.8)
    fig.suptitle(title, fontsize=9)
    save_figure(fig, path)


def _match_mc(arrays: dict[str, np.ndarray], mc: dict[str, np.ndarray]) -> np.ndarray:
    """Row of ``mc`` for each row of ``arrays`` by (env_index, task_index); -1 if absent."""
    where = {(int(e), int(t)): i for i, (e, t) in enumerate(zip(mc["env_index"],
                                                               mc["task_index"], strict=True))}
    rows = np.array([where.get((int(e), int(t)), -1) for e, t in
                     zip(arrays["env_index"], arrays["task_index"], strict=True)], dtype=int)
    ok = rows >= 0
    if ok.any():
        if not np.allclose(arrays["target"][ok], mc["target"][rows[ok]], atol=1e-6):
            raise ValueError("mc_data tasks have other targets than the data's tasks with the "
                             "same (env_index, task_index): not the same tasks")
        if mc["label"].shape[1:] != arrays["label"].shape[1:]:
            raise ValueError(f"mc_data label grid {mc['label'].shape[1:]} != "
                             f"{arrays['label'].shape[1:]}")
        if not np.allclose(arrays["cell_xy"][ok], mc["cell_xy"][rows[ok]], atol=1e-5):
            raise ValueError("mc_data cells lie elsewhere than the data's cells of the same "
                             "tasks (another subcell_shift setting): not the same labels")
    return rows


def evaluate(checkpoint: str | Path | tuple[FeasibilityNet, dict[str, Any]],
             data: str | Path, out_dir: str | Path | None, *, mc_data: str | Path | None = None,
             n_samples: int = 64, seed: int = 0,
             num_examples: int = 6, progress: bool = True,
             environments: str = "test") -> dict[str, Any]:
    """Evaluates a checkpoint on the test environments recorded in it (or on a held-out set).

    Args:
        checkpoint: A checkpoint path or a loaded ``(model, meta)`` pair.
        data: The dataset the model was trained on (its test environments are used; all
            environments if the checkpoint records no split).
        out_dir: Where ``metrics.json``, ``fea_t.json``, ``reliability.png`` and
            ``examples/*.png`` go; None writes nothing.
        mc_data: A many-trial ground-truth dataset of the same tasks, or None.
        n_samples: N of Eq. 4.
        seed: Seeds the Eq. 4 samplers.
        num_examples: Number of example figures.
        progress: Show a progress bar.
        environments: ``test`` (the checkpoint's test split of ``data``) or ``all`` (every
            environment of ``data``, a held-out dataset collected with another seed; it must
            not be the training dataset).

    Returns:
        The metrics dict (also written to ``metrics.json``).
    """
    model, meta = load_checkpoint(checkpoint) if isinstance(checkpoint, str | Path) \
        else checkpoint
    dataset = load_dataset(data)
    arrays = dataset.stacked((*TRAINING_KEYS, "environment_json"))
    geometry, grid = infer_geometry(arrays)
    if meta.get("image_geometry") is not None and meta["image_geometry"] != geometry:
        raise ValueError(f"data geometry {geometry} != checkpoint's {meta['image_geometry']}")
    split = meta.get("split")
    if environments not in ("test", "all"):
        raise ValueError(f"environments must be 'test' or 'all', got {environments!r}")
    if environments == "all":
        if dataset.digest == meta.get("dataset_manifest_sha256"):
            raise ValueError(f"{data} is the checkpoint's training dataset: evaluate its test "
                             "split (environments='test') or pass a held-out dataset")
        envs = sorted(int(e) for e in np.unique(arrays["env_index"]))
        split_note = "all environments of a held-out dataset"
    elif split and split.get("test"):
        envs, split_note = list(split["test"]), "checkpoint test split"
    else:
        envs, split_note = sorted(int(e) for e in np.unique(arrays["env_index"])), \
            "all environments (checkpoint records no test split)"
    test = select(arrays, np.isin(arrays["env_index"], envs))
    if len(test["label"]) == 0:
        raise ValueError(f"no tasks of the test environments {envs} in {data}")

    steps = ["predict", "mc", "fea_t", "timing", "figures"]
    bar = tqdm(steps, desc="evaluate", disable=not progress)
    bar.set_postfix(step="predict")
    dense, cells = predict_cells(model, test["image"], test["label_uv"])
    label = test["label"].astype(float)
    err = cells - label
    metrics: dict[str, Any] = {
        "num_test_tasks": len(label), "test_envs": envs, "split": split_note,
        "mae_labels": float(np.abs(err).mean()), "brier_labels": float((err ** 2).mean()),
        "ece_labels": expected_calibration_error(cells, label),
        "mae_mc": None, "brier_mc": None, "ece_mc": None, "fea_t_mae_mc": None,
    }
    bar.update()
    bar.set_postfix(step="mc")
    grids = {"labels": label}
    mc_rows = None
    if mc_data is not None:
        mc = load_dataset(mc_data).stacked()
        mc_rows = _match_mc(test, mc)
        ok = mc_rows >= 0
        metrics["mc_tasks_matched"] = int(ok.sum())
        if ok.any():
            mc_label = np.zeros_like(label)
            mc_label[ok] = mc["label"][mc_rows[ok]]
            e = cells[ok] - mc_label[ok]
            metrics.update(mae_mc=float(np.abs(e).mean()), brier_mc=float((e ** 2).mean()),
                           ece_mc=expected_calibration_error(cells[ok], mc_label[ok]),
                           mc_trials_median=float(np.median(mc["trials"][mc_rows[ok]])))
            metrics["mc_note"] = f"{int(ok.sum())}/{len(ok)} test tasks found in {mc_data}"
            grids["mc"] = mc_label
        else:
            metrics["mc_note"] = f"no test task found in {mc_data}: mc metrics are null"
    else:
        metrics["mc_note"] = "no --mc_data given: mc metrics are null"
    bar.update()
    bar.set_postfix(step="fea_t")
    has = {"labels": np.ones(len(label), bool)}
    if "mc" in grids:  # only tasks with an mc ground truth count for the mc errors
        has["mc"] = mc_rows >= 0
    shifts = grid_shifts(test, geometry, grid)
    rows = _fea_t_table(dense, grids, test, geometry, grid, shifts, n_samples, seed, has)
    metrics.update({
        "fea_t_mae": _mae(rows, "fea_t", "labels"),
        "fea_t_mae_south": _mae(rows, "fea_t", "labels", "south"),
        "fea_t_mae_north": _mae(rows, "fea_t", "labels", "north"),
        "fea_t_expected_mae": _mae(rows, "fea_t_expected", "labels"),
        "fea_t_n_samples": n_samples,
    })
    if "mc" in grids:
        metrics.update({
            "fea_t_mae_mc": _mae(rows, "fea_t", "mc"),
            "fea_t_mae_mc_south": _mae(rows, "fea_t", "mc", "south"),
            "fea_t_mae_mc_north": _mae(rows, "fea_t", "mc", "north"),
            "fea_t_expected_mae_mc": _mae(rows, "fea_t_expected", "mc"),
        })
    bar.update()
    bar.set_postfix(step="timing")
    metrics["inference_ms"] = benchmark_inference(model, test["image"][0], threads=1)
    metrics["inference_ms_threads"] = benchmark_inference(model, test["image"][0], threads=None)
    metrics["inference_threads"] = torch.get_num_threads()
    bar.update()
    bar.set_postfix(step="figures")
    metrics = json_safe(metrics)
    if out_dir is not None:
        out = Path(out_dir)
        (out / "examples").mkdir(parents=True, exist_ok=True)
        truth_name = "mc" if "mc" in grids else "labels"
        ok, truth = has[truth_name], grids[truth_name]
        rel = reliability_bins(cells[ok], truth[ok])
        _plot_reliability(rel, f"reliability vs {truth_name} ({int(ok.sum())} test tasks, "
                          f"ECE {expected_calibration_error(cells[ok], truth[ok]):.3f})",
                          out / "reliability.png")
        for i in range(min(num_examples, len(label))):
            truths = {k: g[i] for k, g in grids.items() if has[k][i]}
            _plot_example(test["image"][i], dense[i], truths, geometry, grid, shifts[i],
                          f"env {int(test['env_index'][i])} task {int(test['task_index'][i])}",
                          out / "examples" / f"task_{int(test['task_index'][i]):05d}.png")
        write_json(out / "fea_t.json", json_safe(rows))
        write_json(out / "reliability.json", json_safe(rel))
        write_json(out / "metrics.json", json_safe(metrics))
    bar.update()
    bar.close()
    return metrics


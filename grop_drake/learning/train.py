"""Training of Psi on feasibility shards: environment split, soft-label BCE, early stopping.

The loss is the binary cross-entropy between the predicted success probability at every
labelled cell and the cell's success rate (a soft label in [0, 1]). The prediction at a cell is
the dense *probability* map ``sigmoid(logits)`` sampled bilinearly at the cell's continuous
pixel coordinates ``label_uv`` -- the same lookup :meth:`~grop_drake.feasibility.Heatmap.fea_m`
does at run time -- so pixels away from cell centres are not supervised by it. With the default
``TrainConfig.dense_weight`` a second term asks the pixels inside the grid that no cell sample
reads to match the label grid's bilinear interpolation (the value that
``Heatmap.from_label_grid`` gives there), and ``outside_weight`` pulls pixels outside the grid
towards 0; without them the dense map shows stripes of arbitrary values between the supervised
cell rows. The monitored validation loss is
the cell term alone.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import json
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.nn import functional as F
from tqdm import tqdm

from grop_drake.dataset.store import Dataset, load_dataset
from grop_drake.fileio import json_safe
from grop_drake.learning.checkpoint import save_checkpoint
from grop_drake.learning.config import ModelConfig, TrainConfig
from grop_drake.learning.data import (
    dense_targets,
    flip_batch,
    infer_geometry,
    sample_at_uv,
    split_by_environment,
)
from grop_drake.learning.errors import TrainingError
from grop_drake.learning.models import FeasibilityNet, build_model, count_parameters

__all__ = ["TrainResult", "TrainingError", "cell_loss", "predict_cells", "torch_determinism",
           "train", "training_loss"]

_EPS = 1e-6


@dataclass
class TrainResult:
    """What :func:`train` produced.

    Attributes:
        model: The best model (lowest validation loss), eval mode.
        model_config: Its configuration (input size set from the data).
        history: One dict per epoch (``epoch``, ``train_loss``, ``val_loss``, ``val_mae``,
            ``seconds``).
        best_epoch: 1-based epoch of the best model (0: the initial model).
        best_val_loss: Its validation loss.
        split: The environment split.
        log: The full training log (also written to ``train_log.json``).
        checkpoint: The checkpoint path, or None when no output folder was given.
    """

    model: FeasibilityNet
    model_config: ModelConfig
    history: list[dict[str, float]]
    best_epoch: int
    best_val_loss: float
    split: dict[str, list[int]]
    log: dict[str, Any]
    checkpoint: Path | None


@contextlib.contextmanager
def torch_determinism(seed: int, num_threads: int, deterministic: bool = True) -> Iterator[None]:
    """Seeds torch and fixes its threads and determinism for the block, then restores them.

    The global CPU RNG state, thread count and ``use_deterministic_algorithms`` flag are put
    back on exit, so a caller's torch state is untouched.
    """
    threads = torch.get_num_threads()
    was_det = torch.are_deterministic_algorithms_enabled()
    with torch.random.fork_rng(devices=[]):
        try:
            torch.manual_seed(seed)
            torch.set_num_threads(num_threads)
            torch.use_deterministic_algorithms(deterministic)
            yield
        finally:
            torch.use_deterministic_algorithms(was_det)
            torch.set_num_threads(threads)


def cell_loss(logits: torch.Tensor, label: torch.Tensor, label_uv: torch.Tensor) -> torch.Tensor:
    """Mean soft-label BCE at the labelled cells (probabilities sampled at ``label_uv``)."""
    p = sample_at_uv(torch.sigmoid(logits), label_uv).clamp(_EPS, 1 - _EPS)
    return F.binary_cross_entropy(p, label)


def training_loss(logits: torch.Tensor, label: torch.Tensor, label_uv: torch.Tensor,
                  dense_weight: float = 0.0, outside_weight: float = 0.0) -> torch.Tensor:
    """:func:`cell_loss` plus the optional dense and outside-grid terms of TrainConfig.

    Dense term: mean BCE against :func:`~grop_drake.learning.data.dense_targets` at the pixels
    inside the grid that no cell sample reads (outside every cell's bilinear footprint, e.g.
    the pixel rows between two cell rows), so it fills the gaps without biasing the values
    the cell term fits. Outside term: mean ``-log(1 - p)`` at the pixels outside the grid.
    """
    loss = cell_loss(logits, label, label_uv)
    if dense_weight <= 0 and outside_weight <= 0:
        return loss
    p = torch.sigmoid(logits).clamp(_EPS, 1 - _EPS)
    target, inside, footprint = dense_targets(label, label_uv, logits.shape[-2],
                                              logits.shape[-1])
    gaps = inside & ~footprint
    if dense_weight > 0 and bool(gaps.any()):
        loss = loss + dense_weight * F.binary_cross_entropy(p[gaps], target[gaps])
    if outside_weight > 0 and not bool(inside.all()):
        loss = loss - outside_weight * torch.log1p(-p[~inside]).mean()
    return loss


def predict_cells(model: FeasibilityNet, images: np.ndarray | torch.Tensor,
                  label_uv: np.ndarray | torch.Tensor,
                  batch_size: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """Dense heatmaps and their cell samples for a stack of images (eval mode, no grad).

    Returns:
        ``(dense (N, H, W), cells (N, rows, cols))`` as float numpy arrays.
    """
    images = torch.as_tensor(np.asarray(images))
    uv = torch.as_tensor(np.asarray(label_uv), dtype=torch.float32)
    dense, cells = [], []
    for i in range(0, len(images), batch_size):
        p = model.predict(images[i:i + batch_size])
        dense.append(p[:, 0].numpy())
        cells.append(sample_at_uv(p, uv[i:i + batch_size]).numpy())
    if not dense:
        h, w = images.shape[1:3]
        return np.zeros((0, h, w)), np.zeros((0,) + tuple(uv.shape[1:3]))
    return np.concatenate(dense).astype(float), np.concatenate(cells).astype(float)


def _evaluate(model: FeasibilityNet, t: dict[str, torch.Tensor],
              idx: torch.Tensor) -> tuple[float, float]:
    if len(idx) == 0:
        return float("nan"), float("nan")
    _, cells = predict_cells(model, t["image"][idx], t["label_uv"][idx])
    label = t["label"][idx].numpy().astype(float)
    p = np.clip(cells, _EPS, 1 - _EPS)
    bce = -(label * np.log(p) + (1 - label) * np.log(1 - p)).mean()
    return float(bce), float(np.abs(cells - label).mean())


def _plot_curve(history: list[dict[str, float]], best_epoch: int, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5, 3.2), dpi=120)
    ax = fig.add_subplot()
    ep = [h["epoch"] for h in history]
    ax.plot(ep, [h["train_loss"] for h in history], label="train")
    ax.plot(ep, [h["val_loss"] for h in history], label="val")
    if best_epoch > 0:
        ax.axvline(best_epoch, color="gray", ls="--", lw=0.8, label="best")
    ax.set_xlabel("epoch")
    ax.set_ylabel("BCE at labelled cells")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)


def _to_tensors(arrays: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
    return {"image": torch.from_numpy(np.ascontiguousarray(arrays["image"])),
            "label": torch.from_numpy(arrays["label"].astype(np.float32)),
            "label_uv": torch.from_numpy(arrays["label_uv"].astype(np.float32))}


def train(data: str | Path | Dataset | dict[str, np.ndarray], out_dir: str | Path | None,
          model_config: ModelConfig, train_config: TrainConfig, *,
          dataset_sha256: str | None = None, progress: bool = True) -> TrainResult:
    """Trains Psi with Adam and early stopping on the validation loss.

    Args:
        data: A dataset directory or :class:`~grop_drake.dataset.store.Dataset` (read through
            the verifying reader; the checkpoint records its manifest digest), or stacked
            arrays (then ``dataset_sha256`` is what is recorded).
        out_dir: Run folder for ``model.pt`` (best model, rewritten on each improvement),
            ``train_log.json`` and ``learning_curve.png``; None writes nothing.
        model_config: The architecture; its input size is set from the images.
        train_config: Hyper-parameters, split fractions, seed.
        dataset_sha256: The digest to record with stacked arrays; with a dataset it must be
            None or equal to the dataset's own digest.
        progress: Show a tqdm progress bar over epochs.

    Returns:
        The :class:`TrainResult`.
    """
    cfg = train_config
    if isinstance(data, dict):
        arrays = data
    else:
        dataset = data if isinstance(data, Dataset) else load_dataset(data)
        if dataset_sha256 is not None and dataset_sha256 != dataset.digest:
            raise ValueError(f"dataset_sha256 {dataset_sha256[:12]}... is not the digest of "
                             f"{dataset.directory} ({dataset.digest[:12]}...)")
        arrays = dataset.stacked()
        dataset_sha256 = dataset.digest
    geometry, grid = infer_geometry(arrays)
    model_config = dataclasses.replace(model_config, input_height=geometry.height,
                                       input_width=geometry.width)
    try:
        split = split_by_environment(arrays["env_index"], cfg.val_fraction, cfg.test_fraction,
                                     cfg.seed)
    except ValueError as e:
        raise TrainingError(str(e)) from e
    if cfg.val_fraction > 0 and not split["val"]:
        n = len(np.unique(arrays["env_index"]))
        raise TrainingError(f"the validation split is empty ({n} environments, val_fraction "
                            f"{cfg.val_fraction}): collect more environments (>= 3) or pass "
                            f"val_fraction=0 to monitor the training loss instead")
    env = arrays["env_index"]
    idx = {k: torch.from_numpy(np.flatnonzero(np.isin(env, v))) for k, v in split.items()}
    t = _to_tensors(arrays)
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    ckpt = out / "model.pt" if out is not None else None

    start = time.perf_counter()
    with torch_determinism(cfg.seed, cfg.num_threads, cfg.deterministic):
        model = build_model(model_config)
        opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        gen = torch.Generator().manual_seed(cfg.seed)
        monitor = "val" if len(idx["val"]) else "train"
        model.eval()
        best_loss = _evaluate(model, t, idx[monitor])[0]
        best_state, best_epoch, bad, stopped = copy.deepcopy(model.state_dict()), 0, 0, "epochs"
        history: list[dict[str, float]] = []
        n_train = len(idx["train"])
        bar = tqdm(range(1, cfg.epochs + 1), desc=f"train {model_config.name}", unit="epoch",
                   disable=not progress, dynamic_ncols=True)
        for epoch in bar:
            model.train()
            order = idx["train"][torch.randperm(n_train, generator=gen)]
            total, count = 0.0, 0
            for i in range(0, n_train, cfg.batch_size):
                b = order[i:i + cfg.batch_size]
                rows = torch.rand(len(b), generator=gen) < 0.5 if cfg.flip_rows else None
                cols = torch.rand(len(b), generator=gen) < 0.5 if cfg.flip_cols else None
                image, label, uv = flip_batch(t["image"][b], t["label"][b], t["label_uv"][b],
                                              rows, cols)
                loss = training_loss(model(image), label, uv, cfg.dense_weight,
                                     cfg.outside_weight)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                total += float(loss.detach()) * len(b)
                count += len(b)
            train_loss = total / max(count, 1)
            model.eval()
            val_loss, val_mae = _evaluate(model, t, idx["val"])
            monitored = val_loss if monitor == "val" else _evaluate(model, t, idx["train"])[0]
            history.append({"epoch": epoch, "train_loss": train_loss, "val_loss": val_loss,
                            "val_mae": val_mae, "seconds": time.perf_counter() - start})
            bar.set_postfix(train=f"{train_loss:.4f}", val=f"{val_loss:.4f}",
                            mae=f"{val_mae:.3f}")
            if monitored < best_loss - cfg.min_delta:
                best_loss, best_epoch, bad = monitored, epoch, 0
                best_state = copy.deepcopy(model.state_dict())
                if ckpt is not None:
                    save_checkpoint(ckpt, model, model_config, cfg, dataset_sha256,
                                    {"best_epoch": epoch, f"{monitor}_loss": monitored},
                                    split=split, image_geometry=geometry, label_grid=grid)
            else:
                bad += 1
                if bad >= cfg.patience:
                    stopped = "early_stopping"
                    break
            if cfg.max_train_seconds is not None and \
                    time.perf_counter() - start > cfg.max_train_seconds:
                stopped = "time_limit"
                break
        bar.close()
        model.load_state_dict(best_state)
        model.eval()
        test_loss, test_mae = _evaluate(model, t, idx["test"])
    elapsed = time.perf_counter() - start

    log = {
        "model_config": model_config.to_dict(),
        "train_config": cfg.to_dict(),
        "dataset": str(data) if isinstance(data, str | Path) else None,
        "dataset_manifest_sha256": dataset_sha256,
        "image_geometry": dataclasses.asdict(geometry),
        "label_grid": dataclasses.asdict(grid),
        "split": split,
        "num_tasks": {k: len(v) for k, v in idx.items()},
        "num_params": count_parameters(model),
        "monitor": f"{monitor}_loss",
        "history": history,
        "best_epoch": best_epoch,
        "best_val_loss": best_loss,
        "test_loss": test_loss,
        "test_mae": test_mae,
        "stopped": stopped,
        "elapsed_s": elapsed,
        "torch_version": str(torch.__version__),
    }
    if out is not None:
        metrics = {k: log[k] for k in ("best_epoch", "best_val_loss", "test_loss", "test_mae",
                                       "elapsed_s", "stopped")}
        save_checkpoint(ckpt, model, model_config, cfg, dataset_sha256, json_safe(metrics),
                        split=split, image_geometry=geometry, label_grid=grid)
        (out / "train_log.json").write_text(json.dumps(json_safe(log), indent=1))
        _plot_curve(history, best_epoch, out / "learning_curve.png")
    return TrainResult(model, model_config, history, best_epoch, best_loss, split, log, ckpt)


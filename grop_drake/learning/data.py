"""Stacked feasibility arrays: the environment split, augmentation and label sampling.

Datasets are read with :func:`grop_drake.dataset.store.load_dataset` (the one verifying
reader; ``load_dataset(dir).stacked()`` gives the arrays used here): the format is defined
once, in that numpy-only module.
"""

from __future__ import annotations

import numpy as np
import torch
from torch.nn import functional as F

from grop_drake.dataset.store import DatasetError
from grop_drake.feasibility.image_geometry import LabelGrid, TopDownImageGeometry

__all__ = [
    "dense_targets",
    "flip_batch",
    "grid_shifts",
    "infer_geometry",
    "sample_at_uv",
    "select",
    "split_by_environment",
]


def select(arrays: dict[str, np.ndarray], mask: np.ndarray) -> dict[str, np.ndarray]:
    """The rows of every stacked array where ``mask`` (or at integer indices) holds."""
    return {k: v[mask] for k, v in arrays.items()}


def infer_geometry(arrays: dict[str, np.ndarray]) -> tuple[TopDownImageGeometry, LabelGrid]:
    """The image geometry and label grid consistent with the stacked arrays.

    The image size comes from ``image``; metres per pixel and the grid pitches are fitted from
    ``cell_xy``, ``target`` and ``label_uv`` (``world = target + (uv - size/2) * s``). Each
    sample's cells may be the grid translated by up to half a cell (a dataset collected with
    ``CollectParams.subcell_shift``; :func:`grid_shifts` gives the translations).

    Raises:
        DatasetError: If the arrays are not consistent with one such geometry.
    """
    _, h, w, _ = arrays["image"].shape
    _, rows, cols = arrays["label"].shape
    d = arrays["cell_xy"][0].astype(float) - arrays["target"][0, :2]
    uv = arrays["label_uv"][0].astype(float)
    # Centred: a sample's own translation drops out of the fit.
    du = (uv[..., 0] - uv[..., 0].mean()).ravel()
    dv = (uv[..., 1] - uv[..., 1].mean()).ravel()
    dy = (d[..., 1] - d[..., 1].mean()).ravel()
    dx = (d[..., 0] - d[..., 0].mean()).ravel()
    s_u = float(du @ dy / (du @ du)) if du @ du > 1e-12 else None
    s_v = float(dv @ dx / (dv @ dv)) if dv @ dv > 1e-12 else None
    # One row or one column: only the other axis fits (the pixels are square); a single
    # cell: neither does (refused below).
    s_u = s_u if s_u is not None else (s_v if s_v is not None else 0.0)
    s_v = s_v if s_v is not None else s_u
    if not (s_u > 0 and abs(s_u - s_v) <= 1e-4 * s_u):
        raise DatasetError(f"label_uv and cell_xy imply non-square or invalid pixels "
                               f"({s_u:.6g} vs {s_v:.6g} m/px)")
    pitch_along = float(np.mean(np.diff(d[:, 0, 0]))) if rows > 1 else 4 * s_v
    pitch_across = float(np.mean(np.diff(d[0, :, 1]))) if cols > 1 else 2 * s_u
    geometry = TopDownImageGeometry(int(w), int(h), _round7(s_u))
    grid = LabelGrid(int(rows), int(cols), _round7(pitch_along), _round7(pitch_across))
    grid_shifts(arrays, geometry, grid)  # every sample: a translated grid, or refused
    return geometry, grid


def grid_shifts(arrays: dict[str, np.ndarray], geometry: TopDownImageGeometry,
                grid: LabelGrid) -> np.ndarray:
    """Per-sample translation [dx, dy] (world metres) of the label grid, shape (B, 2).

    Zero for the paper's grid (centred on the target); within half a cell along and across
    for a dataset collected with ``CollectParams.subcell_shift``. The truth heatmap of sample
    ``i`` is ``Heatmap.from_label_grid(label[i], grid, geometry, target[i] + shift[i])``.

    Raises:
        DatasetError: A sample's ``label_uv`` is not the grid's ``cell_uv`` up to one such
            translation, or its ``cell_xy`` disagrees with it.
    """
    uv = np.asarray(arrays["label_uv"], dtype=float)
    resid = uv - grid.cell_uv(geometry)[None]
    shift_uv = resid.mean(axis=(1, 2))  # (B, 2) [u, v] pixels
    if not np.allclose(resid, shift_uv[:, None, None], atol=1e-3):
        raise DatasetError("label_uv is not the cell_uv of a regular label grid (up to a "
                           "translation per sample)")
    s = geometry.meters_per_pixel
    shift = np.stack([shift_uv[:, 1] * s, shift_uv[:, 0] * s], -1)  # [dx, dy] metres
    half = np.array([grid.pitch_along, grid.pitch_across]) / 2
    if np.any(np.abs(shift) > half + 1e-3 * s):
        raise DatasetError(f"label_uv is a grid translated by more than half a cell "
                           f"(largest |shift| {np.abs(shift).max(axis=0).round(4).tolist()} m, "
                           f"half a cell {half.tolist()} m)")
    cells = grid.offsets()[None] + np.asarray(arrays["target"], dtype=float)[:, None, None, :2] \
        + shift[:, None, None]
    if not np.allclose(cells, arrays["cell_xy"], atol=1e-4 + 1e-3 * s):
        raise DatasetError("cell_xy is not the label grid at the position label_uv implies")
    return shift


def _round7(x: float) -> float:
    """Rounds to 7 significant digits (the precision of the float32 cell coordinates)."""
    return float(f"{x:.7g}")


def split_by_environment(env_index: np.ndarray, val_fraction: float, test_fraction: float,
                         seed: int) -> dict[str, list[int]]:
    """Splits the environments (not the tasks) into train / val / test.

    The sorted unique environment ids are permuted with ``numpy.random.default_rng(seed)``;
    the first ``round(test_fraction * E)`` go to test, the next ``round(val_fraction * E)`` to
    val (each at least 1 when its fraction is > 0 and at least 3 environments exist), the rest
    to train. No environment is in two splits.

    Raises:
        ValueError: If no environment would be left for training.

    Returns:
        ``{"train": [...], "val": [...], "test": [...]}`` sorted environment ids.
    """
    envs = np.unique(np.asarray(env_index))
    n = len(envs)
    perm = envs[np.random.default_rng(seed).permutation(n)]

    def count(frac: float) -> int:
        k = int(round(frac * n))
        return max(k, 1) if frac > 0 and n >= 3 else k

    n_test, n_val = count(test_fraction), count(val_fraction)
    if n_test + n_val >= n:
        raise ValueError(f"{n} environments cannot be split into train/val/test with "
                         f"fractions {val_fraction}, {test_fraction}")
    test = perm[:n_test]
    val = perm[n_test:n_test + n_val]
    train = perm[n_test + n_val:]
    return {k: sorted(int(e) for e in v) for k, v in
            (("train", train), ("val", val), ("test", test))}


def flip_batch(image: torch.Tensor, label: torch.Tensor, label_uv: torch.Tensor,
               rows: torch.Tensor | None = None,
               cols: torch.Tensor | None = None) -> tuple[torch.Tensor, ...]:
    """Label-consistent flips of a batch, applied per sample where the masks are True.

    A row flip (along the table axis, world x -> 2 y_x - x) reverses the image rows and the
    label rows and maps each cell's ``v -> H - v``; a column flip (across the table) reverses
    the columns and maps ``u -> W - u``. The cell coordinates are transformed too, so the
    result is correct even for a grid that is not symmetric about the image centre.

    Args:
        image: (B, H, W, C) images.
        label: (B, rows, cols) labels.
        label_uv: (B, rows, cols, 2) pixel coordinates [u, v] of the cells.
        rows: (B,) bool, which samples to flip along the table; None: none.
        cols: (B,) bool, which samples to flip across the table; None: none.

    Returns:
        The (image, label, label_uv) of the flipped batch (new tensors).
    """
    h, w = image.shape[1], image.shape[2]
    image, label, label_uv = image.clone(), label.clone(), label_uv.clone()
    for mask, img_dim, lab_dim, coord, size in ((rows, 1, 1, 1, h), (cols, 2, 2, 0, w)):
        if mask is None or not bool(mask.any()):
            continue
        idx = torch.nonzero(mask).flatten()
        image[idx] = image[idx].flip(img_dim)
        label[idx] = label[idx].flip(lab_dim)
        uv = label_uv[idx].flip(lab_dim)
        uv[..., coord] = size - uv[..., coord]
        label_uv[idx] = uv
    return image, label, label_uv


def sample_at_uv(dense: torch.Tensor, uv: torch.Tensor) -> torch.Tensor:
    """Bilinear samples of a dense map at continuous pixel coordinates.

    Matches :func:`~grop_drake.feasibility.bilinear_sample` (pixel centres at ``i + 0.5``,
    border-clamped) via ``grid_sample(align_corners=False, padding_mode="border")`` with
    ``u / W * 2 - 1`` and ``v / H * 2 - 1``.

    Args:
        dense: (B, 1, H, W) map (logits or probabilities).
        uv: (B, rows, cols, 2) pixel coordinates [u, v].

    Returns:
        (B, rows, cols) samples.
    """
    h, w = dense.shape[-2:]
    scale = torch.tensor([2.0 / w, 2.0 / h], dtype=dense.dtype)
    grid = uv.to(dense.dtype) * scale - 1.0
    return F.grid_sample(dense, grid, mode="bilinear", padding_mode="border",
                         align_corners=False)[:, 0]


def dense_targets(label: torch.Tensor, label_uv: torch.Tensor, height: int,
                  width: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The label grid interpolated to every pixel centre, the grid's extent and the footprints.

    The value at a pixel is the label grid sampled bilinearly *in grid space* (clamped to the
    border cells), i.e. exactly what :meth:`grop_drake.feasibility.heatmap.Heatmap.from_label_grid`
    returns there. The pixel -> grid map is the affine map fitted by the (regular) cell
    coordinates ``label_uv`` of each sample, so flipped samples are handled too.

    Args:
        label: (B, rows, cols) labels.
        label_uv: (B, rows, cols, 2) cell pixel coordinates [u, v] of a regular grid.
        height: Image height H.
        width: Image width W.

    Returns:
        ``(target, inside, footprint)``, each (B, 1, H, W): the interpolated labels; the pixel
        centres within the cells' squares; the pixels that the bilinear sampling at some cell
        centre reads (closer than 1 px to it along both axes).
    """
    b, rows, cols = label.shape
    uv = label_uv.to(torch.float32)
    u0, v0 = uv[:, 0, 0, 0], uv[:, 0, 0, 1]
    du = uv[:, 0, 1, 0] - u0 if cols > 1 else torch.ones(b)
    dv = uv[:, 1, 0, 1] - v0 if rows > 1 else torch.ones(b)
    u = torch.arange(width, dtype=torch.float32) + 0.5
    v = torch.arange(height, dtype=torch.float32) + 0.5
    c = (u[None, :] - u0[:, None]) / du[:, None] + 0.5  # (B, W) continuous column
    r = (v[None, :] - v0[:, None]) / dv[:, None] + 0.5  # (B, H) continuous row
    gx = (c / cols * 2 - 1)[:, None, :].expand(b, height, width)
    gy = (r / rows * 2 - 1)[:, :, None].expand(b, height, width)
    target = F.grid_sample(label[:, None].to(torch.float32), torch.stack([gx, gy], -1),
                           mode="bilinear", padding_mode="border", align_corners=False)
    inside = (((c >= 0) & (c <= cols))[:, None, :] & ((r >= 0) & (r <= rows))[:, :, None])
    # Pixel distance to the nearest cell centre along each axis.
    near_c = (c - 0.5 - torch.round(c - 0.5)).abs() * du.abs()[:, None] < 1.0
    near_r = (r - 0.5 - torch.round(r - 0.5)).abs() * dv.abs()[:, None] < 1.0
    footprint = inside & near_c[:, None, :] & near_r[:, :, None]
    return target, inside[:, None], footprint[:, None]

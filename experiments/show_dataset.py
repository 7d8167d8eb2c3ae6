"""Draws dataset instances (IM^y with the label heatmap overlaid) and a label histogram.

    python -m experiments.show_dataset DIR --out dataset.png [--count 12] [--columns 6]

Images are shown transposed so that the banquet table runs horizontally: world +x to the
right, world +y up (the robot's start side, y < 0, is at the bottom). Each label cell is
drawn at its pixel position (``label_uv``), coloured by its success rate; the red cross is
the target y (the image centre).
"""

from __future__ import annotations

import sys

import numpy as np

from grop_drake.cli import (
    ArgumentParser,
    add_output_arguments,
    claim_output,
    positive_int,
    run_main,
)
from grop_drake.dataset.store import DatasetError, load_dataset
from grop_drake.fileio import save_figure


def _cell_extent(label_uv: np.ndarray) -> tuple[float, float, float, float]:
    """(v_min, v_max, u_min, u_max) of the cells' squares in pixels (display axes: v, u)."""
    u = label_uv[..., 0]
    v = label_uv[..., 1]
    rows, cols = u.shape
    du = (u[0, -1] - u[0, 0]) / (cols - 1) if cols > 1 else 2.0
    dv = (v[-1, 0] - v[0, 0]) / (rows - 1) if rows > 1 else 4.0
    return (v.min() - dv / 2, v.max() + dv / 2, u.min() - du / 2, u.max() + du / 2)


def draw_instance(ax, task: dict, cmap) -> None:
    """One transposed image with its heatmap, target and title."""
    image = task["image"]
    h, w = image.shape[:2]
    label = task["label"]
    # Display x = image row v (world x), display y = image column u (world y), y up.
    ax.imshow(image.transpose(1, 0, 2), origin="lower", extent=(0, h, 0, w),
              interpolation="nearest")
    rgba = cmap(label.T)
    # Failing cells only tint the image so the chairs stay visible under them.
    rgba[..., 3] = 0.25 + 0.6 * label.T
    ax.imshow(rgba, origin="lower", extent=_cell_extent(task["label_uv"]),
              interpolation="nearest")
    ax.plot([h / 2], [w / 2], marker="x", color="red", markersize=7, mew=2)
    ax.set_xlim(0, h)
    ax.set_ylim(0, w)
    ax.set_xticks([])
    ax.set_yticks([])
    y = task["target"]
    ax.set_title(f"env {int(task['env_index'])} task {int(task['task_index'])}: "
                 f"{label.mean():.2f}\ny=({y[0]:+.2f}, {y[1]:+.2f})", fontsize=7)


def build_parser() -> ArgumentParser:
    parser = ArgumentParser("python -m experiments.show_dataset", __doc__)
    parser.add_argument("dataset", help="dataset directory")
    add_output_arguments(parser, help_out="PNG to write", resume=False)
    parser.add_argument("--count", type=positive_int, default=12, help="instances to draw")
    parser.add_argument("--columns", type=positive_int, default=6, help="panels per row")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return run_main(lambda: _run(args))


def _run(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    dataset = load_dataset(args.dataset)
    if len(dataset) == 0:
        raise DatasetError(f"{args.dataset}: no shards yet")
    tasks = list(dataset.tasks())
    out = claim_output(args.out, args, folder=False)
    # Spread the shown instances over the dataset (hence over environments).
    count = max(1, min(args.count, len(tasks)))
    picks = np.unique(np.linspace(0, len(tasks) - 1, count).round().astype(int))
    columns = max(1, min(args.columns, len(picks)))
    grid_rows = -(-len(picks) // columns)
    h, w = tasks[0]["image"].shape[:2]
    panel = 1.8
    fig = plt.figure(figsize=(panel * columns + 1.2, panel * (w / h) * grid_rows * 0.62 + 2.6),
                     layout="constrained")
    spec = fig.add_gridspec(grid_rows + 1, columns, height_ratios=[1.0] * grid_rows + [0.8])
    cmap = plt.get_cmap("viridis")
    for i, index in enumerate(picks):
        draw_instance(fig.add_subplot(spec[i // columns, i % columns]), tasks[index], cmap)
    ax = fig.add_subplot(spec[grid_rows, :])
    labels = np.concatenate([t["label"].ravel() for t in tasks])
    n = int(dataset.params["trials"])
    ax.hist(labels, bins=np.linspace(-0.5 / n, 1 + 0.5 / n, n + 2), color="tab:blue")
    ax.set_yscale("log")
    ax.set_xlabel(f"label (success rate over N={n} trials)")
    ax.set_ylabel("cells")
    ax.set_title(f"{len(tasks)} tasks, {labels.size} cells, mean label {labels.mean():.3f}, "
                 f"{(labels > 0).mean():.1%} cells with any success", fontsize=9)
    fig.colorbar(plt.cm.ScalarMappable(cmap=cmap), ax=fig.axes[:len(picks)], shrink=0.6,
                 label="success rate")
    save_figure(fig, out, dpi=130)
    plt.close(fig)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Where physics and the kinematic model disagree, read from a dataset labelled by ``both``.

A dataset collected with ``--judge both`` holds, for every trial, physics' verdict
(``trial_success``, ``trial_reason``) and the kinematic verdict of the same attempt
(``trial_kinematic_success``). In the fast physics mode a kinematic failure is not
simulated (:mod:`grop_drake.station.physics`), so the judges can only disagree on kinematic
successes; :func:`judge_disagreement` counts them

* per label cell (the grid is centred on the target: a cell is a stance relative to it),
* by the landed base's distance to the table's rectangle and to the nearest chair (and
  whether a person sits there),
* by the target's class (own-side interior, far side, end seat; the side is the landed
  base's),
* by physics' reason (``robot_contact``: the robot touched the world; ``placement``: the
  object did not come to rest upright on its target),

and :func:`plot_disagreement` draws the per-cell fraction and the landed poses in the
target's frame. Functions of the dataset only: the same data give the same numbers.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence

import numpy as np

from grop_drake.dataset.store import Dataset, DatasetError, read_shard
from grop_drake.fileio import save_figure
from grop_drake.studies.goal_rivals import side_class
from grop_drake.trials.trial import FailureReason
from grop_drake.world.scene import Environment

__all__ = ["CHAIR_BINS", "TABLE_BINS", "judge_disagreement", "markdown", "plot_disagreement"]

#: Bins (m) of the landed base centre's distance to the table's rectangle.
TABLE_BINS = (0.0, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.75, math.inf)
#: Bins (m) of the landed base centre's distance to the nearest chair's seat centre.
CHAIR_BINS = (0.0, 0.5, 0.7, 0.9, 1.2, math.inf)


def _binned(values: Sequence[float], flags: Sequence[bool], edges: Sequence[float]) -> list:
    v, f = np.asarray(values, dtype=float), np.asarray(flags, dtype=bool)
    out = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        m = (v >= lo) & (v < hi)
        n = int(m.sum())
        out.append({"from_m": lo, "to_m": None if math.isinf(hi) else hi, "kinematic_successes": n,
                    "physics_failures": int(f[m].sum()),
                    "fraction": round(float(f[m].mean()), 4) if n else None})
    return out


def judge_disagreement(dataset: Dataset) -> dict:
    """The two judges' verdicts on every trial of ``dataset`` compared (module docstring).

    Raises:
        DatasetError: the dataset was not labelled by the judge ``both``.
    """
    params = dataset.params
    if params.get("judge") != "both":
        raise DatasetError(f"{dataset.directory}: labelled by the judge "
                           f"{params.get('judge')!r}; the comparison needs both verdicts "
                           f"(collect with --judge both)")
    kin_cells = fail_cells = None
    points: list[list[float]] = []
    table_d, chair_d, person, flags, classes, reasons = [], [], [], [], [], []
    trials = kin_total = phys_total = phys_only = 0
    for path in dataset.shard_paths:
        a = read_shard(path)
        phys, kin = a["trial_success"], a["trial_kinematic_success"]
        env = Environment.from_dict(json.loads(str(a["environment_json"])))
        target = a["target"]
        if kin_cells is None:
            kin_cells = np.zeros(phys.shape[:2], dtype=np.int64)
            fail_cells = np.zeros(phys.shape[:2], dtype=np.int64)
        kin_cells += kin.sum(axis=2)
        fail_cells += (kin & ~phys).sum(axis=2)
        trials += phys.size
        kin_total += int(kin.sum())
        phys_total += int(phys.sum())
        phys_only += int((phys & ~kin).sum())
        chairs = np.array([[c.x, c.y] for c in env.chairs]).reshape(-1, 2)
        occupied = np.array([c.occupied for c in env.chairs], dtype=bool)
        for r, c, k in np.argwhere(kin):
            x = a["trial_landed"][r, c, k].astype(float)
            failed = not bool(phys[r, c, k])
            flags.append(failed)
            table_d.append(env.table.distance_xy(x))
            d = np.linalg.norm(chairs - x[:2], axis=1) if len(chairs) else np.array([math.inf])
            chair_d.append(float(d.min()))
            person.append(bool(occupied[int(d.argmin())]) if len(chairs) else False)
            classes.append(side_class(env.table, target, env.table.side_of(x)))
            reasons.append(FailureReason(int(a["trial_reason"][r, c, k])).name.lower()
                           if failed else "none")
            away = -1.0 if x[1] < target[1] else 1.0  # across: positive away from the table
            points.append([round(float(x[0] - target[0]), 4),
                           round(float(away * (x[1] - target[1])), 4), int(failed)])
    if kin_cells is None:
        raise DatasetError(f"{dataset.directory}: no shards")
    f = np.asarray(flags, dtype=bool)
    by_class = {}
    for name in sorted(set(classes)):
        m = np.asarray(classes) == name
        by_class[name] = {"kinematic_successes": int(m.sum()),
                          "physics_failures": int(f[m].sum()),
                          "fraction": round(float(f[m].mean()), 4)}
    person_m = np.asarray(person, dtype=bool)
    return {
        "experiment": "judge_agreement", "data": str(dataset.directory),
        "params": params, "tasks": len(dataset.shard_paths), "trials": trials,
        "kinematic_successes": kin_total, "physics_successes": phys_total,
        "physics_only_successes": phys_only,
        "trial_agreement": round(1.0 - (kin_total - phys_total + 2 * phys_only) / trials, 6),
        "physics_failure_given_kinematic_success": (
            round(float(f.mean()), 4) if f.size else None),
        "reasons": {str(k): int(v) for k, v in zip(*np.unique(reasons, return_counts=True),
                                               strict=True) if k != "none"},
        "by_table_distance": _binned(table_d, flags, TABLE_BINS),
        "by_chair_distance": _binned(chair_d, flags, CHAIR_BINS),
        "nearest_chair_occupied": {
            str(o): {"kinematic_successes": int((person_m == o).sum()),
                     "physics_failures": int(f[person_m == o].sum()),
                     "fraction": round(float(f[person_m == o].mean()), 4)
                     if (person_m == o).any() else None} for o in (False, True)},
        "by_class": by_class,
        "cells": {"kinematic_successes": kin_cells.tolist(),
                  "physics_failures": fail_cells.tolist()},
        "points": points,
    }


def markdown(results: dict, command: str) -> str:
    """``results.md``."""
    r = results
    lines = [
        "# Where physics and the kinematic model disagree", "",
        f"Command: `{command}`", "",
        f"{r['tasks']} tasks, {r['trials']:,} trials (judge `both`, physics mode "
        f"`{r['params'].get('physics_mode')}`). Kinematic successes {r['kinematic_successes']:,}; "
        f"physics successes {r['physics_successes']:,}; physics successes the kinematic model "
        f"failed: {r['physics_only_successes']} (the fast mode never simulates those). "
        f"Agreement on all trials {r['trial_agreement']:.4f}; physics fails "
        f"{r['physics_failure_given_kinematic_success']} of the kinematic successes "
        f"(reasons: {r['reasons'] or 'none'}).", ""]

    def table(title: str, rows: dict) -> list[str]:
        return [f"| {title} | kinematic successes | physics failures | fraction |",
                "|---|---|---|---|",
                *(f"| {k} | {b['kinematic_successes']} | {b['physics_failures']} | "
                  f"{b['fraction']} |" for k, b in rows.items()), ""]

    def bins(entries: list[dict]) -> dict:
        return {f"{b['from_m']:.2f}–{'∞' if b['to_m'] is None else format(b['to_m'], '.2f')}": b
                for b in entries}

    lines += table("landed base to the table (m)", bins(r["by_table_distance"]))
    lines += table("landed base to the nearest chair (m)", bins(r["by_chair_distance"]))
    lines += table("target class (landed side)", r["by_class"])
    occ = r["nearest_chair_occupied"]
    lines += [f"Nearest chair occupied: {occ['True']['fraction']} of "
              f"{occ['True']['kinematic_successes']} fail in physics; empty: "
              f"{occ['False']['fraction']} of {occ['False']['kinematic_successes']}.", "",
              "![where](judge_agreement.png)", ""]
    return "\n".join(lines)


def plot_disagreement(results: dict, path) -> None:
    """Per-cell fraction of kinematic successes that physics fails, and the landed poses."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kin = np.asarray(results["cells"]["kinematic_successes"], dtype=float)
    fail = np.asarray(results["cells"]["physics_failures"], dtype=float)
    frac = np.where(kin > 0, fail / np.maximum(kin, 1), np.nan)
    fig, axes = plt.subplots(1, 2, figsize=(13, 4))
    im = axes[0].imshow(frac, cmap="magma_r", vmin=0, vmax=1, origin="lower", aspect="auto")
    for (r, c), n in np.ndenumerate(kin):
        if n:
            axes[0].text(c, r, f"{int(n)}", ha="center", va="center", fontsize=6, color="tab:blue")
    axes[0].set(title="physics failures / kinematic successes per label cell (n in blue)",
                xlabel="cell along the table", ylabel="cell across (row)")
    fig.colorbar(im, ax=axes[0], fraction=0.03)
    pts = np.asarray(results["points"], dtype=float).reshape(-1, 3)
    ok, bad = pts[pts[:, 2] == 0], pts[pts[:, 2] == 1]
    axes[1].scatter(ok[:, 0], ok[:, 1], s=4, c="tab:green", label="both succeed")
    axes[1].scatter(bad[:, 0], bad[:, 1], s=8, c="tab:red", label="physics fails")
    axes[1].plot([0], [0], "k+", ms=12, label="target")
    axes[1].set(title="landed base in the target's frame", xlabel="along the table (m)",
                ylabel="away from the table (m)", aspect="equal")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)

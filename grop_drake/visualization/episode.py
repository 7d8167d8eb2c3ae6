"""Episode replays: Meshcat (static HTML) and a top-down matplotlib figure.

* :func:`episode_timeline`: the robot's motion over a whole executed plan (drive along each
  recorded base path, jump to the noisy landing, play the unload arm trajectory, hold during
  loads).
* :func:`replay_episode`: the station in Meshcat with the heatmaps drawn on the floor (one thin
  coloured box per label cell), targets (blue), goals (yellow), landings (green: unload
  succeeded, purple: failed), the robot replayed; saved with ``save_static_html``.
* :func:`save_top_down_png`: the occupancy map (tables, chairs), heatmaps overlaid, targets as
  blue stars, goals as crosses, green dots / purple circles for successful / failed unloads,
  the driven paths.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from grop_drake.feasibility.heatmap import Heatmap
from grop_drake.feasibility.image_geometry import LabelGrid, geometry_from_scenario
from grop_drake.fileio import save_figure
from grop_drake.planning.execution import ExecutionResult
from grop_drake.planning.plans import GropResult
from grop_drake.station import MakeGropStation
from grop_drake.visualization.replay import (
    RobotTimeline,
    mark_point,
    publish_timeline,
    save_static_html,
)
from grop_drake.world.robot import Q_CARRY
from grop_drake.world.scene import CLUTTER_RADII, FLOOR_HALF_EXTENTS

__all__ = ["draw_heatmap", "episode_timeline", "replay_episode", "save_top_down_png",
           "heatmap_rgba"]

SUCCESS_RGBA = (0.1, 0.8, 0.1, 1.0)
FAILURE_RGBA = (0.6, 0.1, 0.8, 1.0)
TARGET_RGBA = (0.1, 0.3, 1.0, 1.0)
GOAL_RGBA = (1.0, 0.8, 0.0, 1.0)


def heatmap_rgba(value: float, alpha: float = 0.85) -> tuple[float, float, float, float]:
    """The colour of a heatmap cell: viridis (perceptually uniform, dark blue 0 -> yellow 1),
    fainter the lower the feasibility (alpha from 0.3 ``alpha`` at 0 to ``alpha`` at 1), so
    infeasible cells do not read as a solid wall."""
    from matplotlib import colormaps

    v = float(np.clip(value, 0.0, 1.0))
    r, g, b, _ = colormaps["viridis"](v)
    return (float(r), float(g), float(b), alpha * (0.3 + 0.7 * v))


def episode_timeline(execution: ExecutionResult, x_init: np.ndarray,
                    hold: float = 0.5) -> RobotTimeline:
    """The robot's motion during an executed plan (see the module docstring)."""
    timeline = RobotTimeline()
    timeline.append(0.0, np.asarray(x_init, dtype=float), Q_CARRY)
    velocity = execution.velocity
    for a in execution.actions:
        if a.base_path is not None and len(a.base_path) >= 2:
            theta = float(a.goal[2]) if a.goal is not None else float(a.start[2])
            timeline.add_base_path(np.asarray(a.base_path)[:, :2], theta, velocity)
        if a.is_unload and not np.allclose(a.landed, timeline.base[-1]):
            timeline.add_base_jump(a.landed)
        if a.arm_waypoints is not None and a.arm_times is not None:
            timeline.add_arm_path(a.arm_times, a.arm_waypoints)
            # Retract along the same (collision-free) path, back to the carry pose.
            timeline.add_arm_path(a.arm_times, a.arm_waypoints[::-1])
        elif not a.is_unload:
            timeline.append(timeline.end_time + max(a.arm_duration, hold), timeline.base[-1],
                            Q_CARRY)
        if not np.allclose(a.end_pose, timeline.base[-1]):
            timeline.add_base_jump(a.end_pose)
    timeline.append(timeline.end_time + hold, timeline.base[-1], timeline.arm[-1])
    return timeline


def _cell_values(heatmap: Heatmap, grid: LabelGrid) -> np.ndarray:
    return heatmap.fea_m(grid.cell_positions(heatmap.target))


def draw_heatmap(meshcat, path: str, heatmap: Heatmap, grid: LabelGrid, z: float = 0.004,
                min_value: float = 0.0) -> int:
    """Draws h^y as thin coloured boxes, one per label cell, on the floor.

    Returns:
        The number of boxes drawn (cells with ``value >= min_value``).
    """
    from pydrake.geometry import Box, Rgba
    from pydrake.math import RigidTransform

    values = _cell_values(heatmap, grid)
    cells = grid.cell_positions(heatmap.target)
    box = Box(0.92 * grid.pitch_along, 0.92 * grid.pitch_across, 0.004)
    count = 0
    for r in range(grid.rows):
        for c in range(grid.cols):
            if values[r, c] < min_value:
                continue
            name = f"{path}/r{r}c{c}"
            meshcat.SetObject(name, box, Rgba(*heatmap_rgba(values[r, c])))
            meshcat.SetTransform(name, RigidTransform([cells[r, c, 0], cells[r, c, 1], z]))
            count += 1
    return count


def replay_episode(scenario, environment, execution: ExecutionResult,
                  result: GropResult | None, meshcat, html_path: str | Path | None = None,
                  x_init: np.ndarray | None = None) -> Path | None:
    """Replays an executed plan in Meshcat (and saves it as static HTML when asked).

    Args:
        scenario: The world description.
        environment: The chair configuration.
        execution: The executed plan.
        result: The planning result (its heatmaps are drawn), or None.
        meshcat: A ``pydrake.geometry.Meshcat``.
        html_path: Where to save the replay (None: do not save).
        x_init: The robot's initial pose (default ``scenario.robot_start``).

    Returns:
        The HTML path, or None.
    """

    station = MakeGropStation(scenario, environment, meshcat=meshcat)
    _, grid = geometry_from_scenario(scenario)
    top = environment.table.top_z
    if result is not None:
        for name, h in result.heatmaps.items():
            draw_heatmap(meshcat, f"/grop/heatmaps/{name}", h, grid)
    for a in execution.unloads:
        mark_point(meshcat, f"/grop/targets/{a.target_name}",
                  [a.target[0], a.target[1], top + 0.02], rgba=TARGET_RGBA)
        if a.goal is not None:
            mark_point(meshcat, f"/grop/goals/{a.target_name}", a.goal[:2], rgba=GOAL_RGBA,
                      radius=0.03)
            mark_point(meshcat, f"/grop/landed/{a.target_name}", a.landed[:2],
                      rgba=SUCCESS_RGBA if a.success else FAILURE_RGBA, radius=0.05)
    start = np.asarray(scenario.robot_start if x_init is None else x_init, dtype=float)
    publish_timeline(station.diagram, station.plant, station.robot,
                     episode_timeline(execution, start), meshcat)
    return save_static_html(meshcat, html_path) if html_path is not None else None


#: The table clutter's colours in the top-down drawing (as their SDFs' diffuse colours).
CLUTTER_COLOURS = {"glass": "teal", "centrepiece": "forestgreen", "candelabra": "goldenrod"}


def draw_scene(ax, environment, occupancy=None) -> None:
    """Draws the occupancy map (if given), the banquet table, the chairs, the table clutter and
    the floor clutter on a matplotlib axis in world coordinates (shared by the episode figure
    and Fig. 4)."""
    from matplotlib.patches import Circle, Rectangle
    from matplotlib.transforms import Affine2D

    if occupancy is not None:
        g = occupancy.grid
        ax.imshow(occupancy.occupied.T, origin="lower", cmap="Greys", alpha=0.35,
                  extent=(g.x0, g.x0 + g.nx * g.resolution, g.y0, g.y0 + g.ny * g.resolution),
                  interpolation="nearest")
    table = environment.table
    (cx, cy), (lx, ly) = table.center, table.size
    ax.add_patch(Rectangle((cx - lx / 2, cy - ly / 2), lx, ly, fill=False, ec="saddlebrown",
                           lw=1.5))
    for chair in environment.chairs:
        patch = Rectangle((chair.x - 0.225, chair.y - 0.225), 0.45, 0.45, fc="indianred",
                          ec="darkred", alpha=0.7)
        patch.set_transform(Affine2D().rotate_around(chair.x, chair.y, chair.yaw)
                            + ax.transData)
        ax.add_patch(patch)

    for item in environment.tabletop:
        ax.add_patch(Circle((item.x, item.y), CLUTTER_RADII[item.kind],
                            fc=CLUTTER_COLOURS[item.kind], ec="black", lw=0.5))
    for item in environment.floor:
        hx, hy = FLOOR_HALF_EXTENTS[item.kind]
        patch = Rectangle((item.x - hx, item.y - hy), 2 * hx, 2 * hy, label=f"floor:{item.kind}",
                          fc="sienna" if item.kind == "bag" else "slategrey", ec="black", lw=0.5)
        patch.set_transform(Affine2D().rotate_around(item.x, item.y, item.yaw) + ax.transData)
        ax.add_patch(patch)


def draw_unloads(ax, execution: ExecutionResult) -> None:
    """Marks each unload's goal (black x) and landing: a green dot for a successful unload,
    a purple circle for a failed one (the paper's Fig. 4 convention)."""
    for a in execution.unloads:
        if a.goal is not None:
            ax.plot(a.goal[0], a.goal[1], "x", color="black", ms=7, zorder=6)
        if a.success:
            ax.plot(a.landed[0], a.landed[1], "o", color="limegreen", ms=9, mec="darkgreen",
                    zorder=7)
        else:
            ax.plot(a.landed[0], a.landed[1], "o", mfc="none", mec="purple", mew=2.0, ms=11,
                    zorder=7)


def save_top_down_png(path: str | Path, environment, execution: ExecutionResult,
                   result: GropResult | None, grid: LabelGrid, occupancy=None,
                   title: str | None = None,
                   targets: Mapping[str, np.ndarray] | None = None,
                   loading_table=None) -> Path:
    """The top-down figure of an episode (see the module docstring).

    Args:
        path: The PNG to write.
        environment: The chair configuration (banquet table and chairs).
        execution: The executed plan.
        result: The planning result (heatmaps, per-side feasibility), or None.
        grid: The label grid (heatmap cells).
        occupancy: The OccupancyMap drawn as the background (tables, chairs), or None.
        title: Figure title.
        targets: Target name -> position (default: the executed unloads' targets).
        loading_table: The loading table's TableGeometry (drawn, and kept inside the frame).
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    fig = Figure(figsize=(10, 6.5), dpi=110)
    ax = fig.add_subplot()
    draw_scene(ax, environment, occupancy)
    table = environment.table
    image = None
    if loading_table is not None:
        (lx0, ly0), (llx, lly) = loading_table.center, loading_table.size
        ax.add_patch(Rectangle((lx0 - llx / 2, ly0 - lly / 2), llx, lly, fill=False,
                               ec="peru", lw=1.5, ls="--"))
        ax.annotate("loading table", (lx0, ly0), ha="center", va="center", fontsize=8,
                    color="peru")
    if result is not None:
        for name, h in result.heatmaps.items():
            values = _cell_values(h, grid)
            t = h.target
            hx, hy = grid.rows * grid.pitch_along / 2, grid.cols * grid.pitch_across / 2
            ax.add_patch(Rectangle((t[0] - hx, t[1] - hy), 2 * hx, 2 * hy, fill=False,
                                   ec="0.5", lw=0.6, ls=":", zorder=2))
            # Infeasible cells stay transparent so the scene shows through.
            image = ax.imshow(np.ma.masked_less(values.T, 0.02), origin="lower", cmap="viridis",
                      vmin=0.0, vmax=1.0, alpha=0.7,
                      extent=(t[0] - hx, t[0] + hx, t[1] - hy, t[1] + hy),
                      interpolation="nearest", zorder=2)
            for (tn, side), f in result.side_feasibility.items():
                if tn == name:
                    dy = -hy - 0.12 if side == "south" else hy + 0.05
                    ax.text(t[0], t[1] + dy, f"{f:.3f}", ha="center", fontsize=8, zorder=5)
    for a in execution.actions:
        if a.base_path is not None:
            p = np.asarray(a.base_path)
            ax.plot(p[:, 0], p[:, 1], "-", color="0.35", lw=1.0, zorder=3)
    names = dict(targets) if targets is not None else {
        a.target_name: a.target for a in execution.unloads}
    for name, t in names.items():
        ax.plot(t[0], t[1], "*", color="blue", ms=14, zorder=6)
        ax.annotate(name, (t[0], t[1]), textcoords="offset points", xytext=(6, 6),
                    color="blue", fontsize=9, zorder=6)
    draw_unloads(ax, execution)
    if execution.actions:
        s = execution.actions[0].start
        ax.plot(s[0], s[1], "o", color="royalblue", ms=7, zorder=6)
    pts = [np.asarray(table.center) - np.asarray(table.size) / 2 - 1.7,
           np.asarray(table.center) + np.asarray(table.size) / 2 + 1.7]
    pts += [a.start[:2] for a in execution.actions] + [a.landed[:2] for a in execution.actions]
    if loading_table is not None:
        pts += [np.asarray(loading_table.center) - np.asarray(loading_table.size) / 2,
                np.asarray(loading_table.center) + np.asarray(loading_table.size) / 2]
    lo, hi = np.min(pts, axis=0) - 0.8, np.max(pts, axis=0) + 0.3
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"{execution.method}: {sum(execution.seats.values())}/"
                 f"{len(execution.seats)} seats set, {execution.total_time:.1f} s", fontsize=9)
    if image is not None:
        fig.colorbar(image, ax=ax, shrink=0.7, label="feasibility Fea^m (cells < 0.02 hidden)")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path)
    return path

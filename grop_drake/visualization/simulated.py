"""An executed plan run by the simulated station, recorded in Meshcat.

:func:`record_simulated_episode` builds the station with one object per unload and the
:class:`~grop_drake.systems.plan_executor.PlanExecutor`, draws the plan on the floor (the
heatmaps of the targets with cells of zero feasibility left out, a perceptual colour map with
a legend, the driven paths, targets, goals and landings), simulates the schedule with
``MeshcatVisualizer`` recording, frames the camera on the banquet table (from its geometry,
so both sides are seen, whatever room the scenario describes) and saves static HTML.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.systems.plan_executor import MakeExecutionSchedule
from grop_drake.systems.simulation import MakeExecutionDiagram, simulate_schedule
from grop_drake.visualization.episode import (
    FAILURE_RGBA,
    GOAL_RGBA,
    SUCCESS_RGBA,
    TARGET_RGBA,
    draw_heatmap,
)
from grop_drake.visualization.replay import mark_point, save_static_html

__all__ = ["LEGEND_MIN_VALUE", "PATH_RGBA", "record_simulated_episode", "set_table_camera"]

#: Heatmap cells below this feasibility are not drawn (a sea of zero cells hides the floor).
LEGEND_MIN_VALUE = 0.02
PATH_RGBA = (0.15, 0.15, 0.15, 1.0)


def set_table_camera(meshcat, table) -> None:
    """Looks down at the banquet table from above one end, high enough that both long sides
    (and the robot beside them) are in view."""
    cx, cy = table.center
    lx, ly = table.size
    height = 1.2 * max(lx, ly) + 1.5
    meshcat.SetCameraPose(camera_in_world=[cx - 0.9 * lx, cy - 0.3 * ly, height],
                          target_in_world=[cx, cy, table.top_z])


def record_simulated_episode(scenario, environment, execution, result, meshcat,
                             html_path: str | Path | None = None, occupancy=None):
    """Simulates ``execution`` (an ExecutionResult) on the station and records it.

    Args:
        scenario: The world description.
        environment: The chair configuration.
        execution: The kinematic execution (its goals, noise draws and arm paths are played).
        result: The planning result (its heatmaps are drawn), or None.
        meshcat: A ``pydrake.geometry.Meshcat`` (None: simulate without drawing or recording).
        html_path: Where to save the recording (None: do not save).
        occupancy: The environment's OccupancyMap (the executor reverses out of tight spots).

    Returns:
        ``(SimulatedExecution, html path or None)``.
    """

    unloads = execution.unloads
    targets = {a.target_name: a.target for a in unloads}
    ed = MakeExecutionDiagram(scenario, environment, max(1, len(unloads)), meshcat,
                              targets=None)
    schedule = MakeExecutionSchedule(execution, scenario, ed.executor.num_objects,
                                     occupancy=occupancy)
    if meshcat is None:  # Meshcat is optional: simulate, draw nothing
        return simulate_schedule(ed, schedule), None
    _, grid = geometry_from_scenario(scenario)
    top = environment.table.top_z
    if result is not None:
        for name, h in result.heatmaps.items():
            draw_heatmap(meshcat, f"/grop/heatmaps/{name}", h, grid,
                         min_value=LEGEND_MIN_VALUE)
    for name, target in targets.items():
        mark_point(meshcat, f"/grop/targets/{name}", [target[0], target[1], top + 0.02],
                   rgba=TARGET_RGBA)
    for a in execution.actions:
        if a.base_path is not None and len(a.base_path) >= 2:
            _draw_path(meshcat, f"/grop/paths/{a.index}", np.asarray(a.base_path))
        if a.is_unload and a.goal is not None:
            mark_point(meshcat, f"/grop/goals/{a.target_name}", a.goal[:2], rgba=GOAL_RGBA,
                       radius=0.03)
            mark_point(meshcat, f"/grop/landed/{a.target_name}", a.landed[:2],
                       rgba=SUCCESS_RGBA if a.success else FAILURE_RGBA, radius=0.05)
    _add_legend(meshcat)
    set_table_camera(meshcat, environment.table)
    simulated = simulate_schedule(ed, schedule, meshcat=meshcat)
    html = save_static_html(meshcat, html_path) if html_path is not None else None
    return simulated, html


def _draw_path(meshcat, path: str, xy: np.ndarray) -> None:
    from pydrake.geometry import Rgba

    points = np.vstack([xy[:, 0], xy[:, 1], np.full(len(xy), 0.01)])
    meshcat.SetLine(path, points, 3.0, Rgba(*PATH_RGBA))


def _add_legend(meshcat) -> None:
    """Meshcat's control panel carries the legend (sliders are the only widgets it has)."""
    meshcat.AddSlider("feasibility 0 = dark blue ... 1 = yellow (viridis)", 0.0, 1.0, 0.01,
                      1.0)

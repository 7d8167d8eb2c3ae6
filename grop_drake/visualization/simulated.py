"""A plan executed in closed loop by the simulated station, recorded in Meshcat.

:func:`record_simulated_episode` builds the station with one object per unload and the
closed-loop :class:`~grop_drake.station.executor.PlanExecutor`, draws the plan on the floor (the
heatmaps of the targets with cells of zero feasibility left out, a perceptual colour map with
a legend, targets and goals), simulates the episode with ``MeshcatVisualizer`` recording, marks
where the base really stopped for each unload (green: the seat is set), frames the camera on
the banquet table (from its geometry, so both sides are seen, whatever room the scenario
describes) and saves static HTML.
"""

from __future__ import annotations

from pathlib import Path

from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.station import MakeExecutionDiagram, simulate_episode
from grop_drake.station.program import ExecutionProgram
from grop_drake.trials.trial import TrialWorld
from grop_drake.visualization.episode import (
    FAILURE_RGBA,
    GOAL_RGBA,
    SUCCESS_RGBA,
    TARGET_RGBA,
    draw_heatmap,
)
from grop_drake.visualization.replay import mark_point, save_static_html

__all__ = ["LEGEND_MIN_VALUE", "record_simulated_episode", "set_table_camera"]

#: Heatmap cells below this feasibility are not drawn (a sea of zero cells hides the floor).
LEGEND_MIN_VALUE = 0.02


def set_table_camera(meshcat, table) -> None:
    """Looks down at the banquet table from above one end, high enough that both long sides
    (and the robot beside them) are in view."""
    cx, cy = table.center
    lx, ly = table.size
    height = 1.2 * max(lx, ly) + 1.5
    meshcat.SetCameraPose(camera_in_world=[cx - 0.9 * lx, cy - 0.3 * ly, height],
                          target_in_world=[cx, cy, table.top_z])


def record_simulated_episode(scenario, environment, result, meshcat,
                             html_path: str | Path | None = None, *, seed: int = 0,
                             on_step=None):
    """Executes ``result``'s p* in closed loop on the station and records it.

    Args:
        scenario: The world description.
        environment: The chair configuration.
        result: The planning result (its p* is executed, its heatmaps drawn).
        meshcat: A ``pydrake.geometry.Meshcat`` (None: simulate without drawing or recording).
        html_path: Where to save the recording (None: do not save).
        seed: The executor's plan seed (pair ``i``: ``(seed, i)``, as ``execute_plan``).
        on_step: Called with the executor's status after each executor step.

    Returns:
        ``(EpisodeResult, html path or None)``.
    """
    program = ExecutionProgram.from_plan(result, seed)
    n = max(1, len(program.unloads))
    world = TrialWorld(scenario, environment, num_objects=n)
    ed = MakeExecutionDiagram(scenario, environment, n, meshcat, world=world, seed=seed)
    if meshcat is None:  # Meshcat is optional: simulate, draw nothing
        return simulate_episode(ed, program, on_step=on_step), None
    _, grid = geometry_from_scenario(scenario)
    top = environment.table.top_z
    for name, h in result.heatmaps.items():
        draw_heatmap(meshcat, f"/grop/heatmaps/{name}", h, grid, min_value=LEGEND_MIN_VALUE)
    for step in program.unloads:
        mark_point(meshcat, f"/grop/targets/{step.target_name}",
                   [step.target[0], step.target[1], top + 0.02], rgba=TARGET_RGBA)
        if step.goal is not None:
            mark_point(meshcat, f"/grop/goals/{step.target_name}", step.goal[:2],
                       rgba=GOAL_RGBA, radius=0.03)
    _add_legend(meshcat)
    set_table_camera(meshcat, environment.table)
    episode = simulate_episode(ed, program, meshcat=meshcat, on_step=on_step)
    for p in episode.placements:
        if p.landed is not None:
            mark_point(meshcat, f"/grop/landed/{p.target_name}", p.landed[:2],
                       rgba=SUCCESS_RGBA if p.success else FAILURE_RGBA, radius=0.05)
    html = save_static_html(meshcat, html_path) if html_path is not None else None
    return episode, html


def _add_legend(meshcat) -> None:
    """Meshcat's control panel carries the legend (sliders are the only widgets it has)."""
    meshcat.AddSlider("feasibility 0 = dark blue ... 1 = yellow (viridis)", 0.0, 1.0, 0.01,
                      1.0)

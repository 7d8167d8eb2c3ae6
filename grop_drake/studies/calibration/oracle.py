"""The world calibration's worker side: DVH's oracle Psi (region ground truth) and the work
unit that runs the baselines on one task at every reach radius.

Oracle Psi (:func:`region_ground_truth`): the shipped FCN was trained on one world, so the
calibration plans DVH with Monte-Carlo ground truth at the cells DVH can read: the free cells
of both sides' regions (``LocationGeometry.region(near(t, side))``) within ``cutoff`` m of the
target, ``trials`` trials each, seeded ``(CALIB_GT_TAG, *task.seed_key, j, r, c, k)`` for
target ``j``; every other cell is 0 (Eq. 4 only ever reads region cells, no noise-free unload
has succeeded from beyond 1.01 m, and with sigma_xy <= 0.1 m a landing 0.2 m closer is a
2-sigma event in the right direction).

One :class:`CalibrationUnit` is one task of one world: Psi (none, oracle or the FCN), then
PETLON and (with Psi) DVH at every reach radius, planned and executed by
:func:`~grop_drake.evaluation.run.run_task`. The task's methods and radii share one
:class:`~grop_drake.task_planning.TaskPlanner` (its memo of the task's plans) and, through
the world's memo (:func:`~grop_drake.trials.cached_trial`), every trial two of them both run, so
sharing changes no record. The reach radius is the planner's explicit
``RandomCloseGoals(reach_radius)``, which is exactly what the candidate's
``baselines.reach_radius`` means (the only reader of that field the baselines have), so the
radii share one world.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from grop_drake.evaluation.context import Context
from grop_drake.evaluation.methods import get_method
from grop_drake.evaluation.records import RunRecord, rounded
from grop_drake.evaluation.run import RunSpec, run_task
from grop_drake.evaluation.tasks import TaskSpec
from grop_drake.feasibility.heatmap import Heatmap, fea_t_expected
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.planning.config import RandomCloseGoals
from grop_drake.planning.evaluators import FeasibilityEvaluator, FixedEvaluator
from grop_drake.planning.locations import LocationGeometry
from grop_drake.task_planning import Location, TaskPlanner
from grop_drake.trials.trial import FailureReason, run_trial
from grop_drake.world.navigation import NavigationError

__all__ = ["CALIB_GT_TAG", "PSI_KINDS", "CalibrationRecord", "CalibrationUnit",
           "baseline_at_radius", "label_heatmaps", "record_key", "region_ground_truth",
           "run_calibration_unit", "side_feasibility"]

CALIB_GT_TAG = 0xCA11B
#: ``petlon``: the PETLON-only screen (PETLON never reads Psi); ``oracle``: region ground
#: truth; ``fcn``: a trained checkpoint.
PSI_KINDS = ("petlon", "oracle", "fcn")
SIDES = ("south", "north")


def region_ground_truth(task: TaskSpec, context: Context, geometry: LocationGeometry,
                        trials: int, cutoff: float, tag: int = CALIB_GT_TAG
                        ) -> dict[str, np.ndarray]:
    """Monte-Carlo success rates at the region cells of both sides of every target (module
    docstring).

    Returns:
        Target name -> ``(rows, cols)`` label grid.
    """
    if int(trials) < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    out = {}
    for j, (name, target) in enumerate(task.target_map().items()):
        label = np.zeros(geometry.label_grid.shape, dtype=float)
        for side in SIDES:
            region = geometry.region(Location.near(name, side))
            if region.is_empty:
                continue
            for pose, (r, c) in zip(region.poses, region.cells, strict=True):
                if np.linalg.norm(pose[:2] - target[:2]) > cutoff:
                    continue
                wins = 0
                for k in range(int(trials)):
                    try:
                        outcome = run_trial(context.world, target, pose,
                                            (tag, *task.seed_key, j, int(r), int(c), k))
                    except NavigationError:  # off the map: every trial fails
                        break
                    if outcome.reason is FailureReason.NAVIGATION_BLOCKED:
                        break  # decided before any randomness: every trial of the cell fails
                    wins += bool(outcome.success)
                label[r, c] = wins / int(trials)
        out[name] = label
    return out


def label_heatmaps(task: TaskSpec, geometry: LocationGeometry,
                   labels: dict[str, np.ndarray]) -> list[Heatmap]:
    """Label grids as :class:`~grop_drake.feasibility.heatmap.Heatmap` objects (for a
    :class:`~grop_drake.planning.evaluators.FixedEvaluator`)."""
    targets = task.target_map()
    return [Heatmap.from_label_grid(labels[n], geometry.label_grid, geometry.image_geometry,
                                    targets[n]) for n in labels]


def side_feasibility(task: TaskSpec, geometry: LocationGeometry,
                     evaluator: FeasibilityEvaluator) -> dict[str, dict[str, float | None]]:
    """Target -> side -> exact Fea^t (Eq. 4's expectation under Smp) of Psi (0: no cell)."""
    out: dict[str, dict[str, float | None]] = {}
    for name in task.names:
        h = evaluator.heatmap(geometry.target_position(name))
        for side in SIDES:
            region = geometry.region(Location.near(name, side))
            out.setdefault(name, {})[side] = (rounded(fea_t_expected(h, region.xy))
                                              if len(region) else 0.0)
    return out


def baseline_at_radius(name: str, radius: float, velocity: float) -> RunSpec:
    """The run of the registry's baseline ``name`` with its "close" set to ``radius`` (m)."""
    method = get_method(name)
    if not isinstance(method.planner.goals, RandomCloseGoals):
        raise ValueError(f"{name} does not choose random close goals")
    return RunSpec(name, velocity, method.planner.replace(goals=RandomCloseGoals(float(radius))))


def record_key(world_id: str, psi: str, task_index: int, radius: float) -> str:
    """Store key of one (world, Psi, task, radius) record."""
    return f"{world_id}/{psi}/{int(task_index)}/{float(radius):.3f}"


@dataclass(frozen=True)
class CalibrationRecord:
    """The baselines on one task of one world at one reach radius.

    Attributes:
        task: Task index.
        env_index: Calibration environment index.
        radius: The baselines' reach radius (m).
        psi: DVH's Psi (:data:`PSI_KINDS`; ``petlon``: no DVH).
        petlon: PETLON's run (the same with every Psi: it never reads it).
        dvh: DVH's run (None in the PETLON-only screen).
        side_fea: Target -> side -> Psi's exact Fea^t (empty in the screen).
        unit_s: Wall seconds of the whole unit (not part of any aggregate).
        psi_s: Of those, the seconds Psi took (ground truth or FCN).
    """

    task: int
    env_index: int
    radius: float
    psi: str
    petlon: RunRecord
    dvh: RunRecord | None
    side_fea: dict[str, dict[str, float | None]]
    unit_s: float = 0.0
    psi_s: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {"task": self.task, "env_index": self.env_index, "radius": self.radius,
                "psi": self.psi, "petlon": self.petlon.to_json(),
                "dvh": self.dvh.to_json() if self.dvh is not None else None,
                "side_fea": self.side_fea, "unit_s": self.unit_s, "psi_s": self.psi_s}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> CalibrationRecord:
        names = {f.name for f in dataclasses.fields(cls)}
        if not isinstance(data, dict) or set(data) != names:
            raise ValueError(f"CalibrationRecord: expected the keys {sorted(names)}")
        return cls(int(data["task"]), int(data["env_index"]), float(data["radius"]),
                   str(data["psi"]), RunRecord.from_json(data["petlon"]),
                   RunRecord.from_json(data["dvh"]) if data["dvh"] is not None else None,
                   data["side_fea"], float(data["unit_s"]), float(data["psi_s"]))


@dataclass(frozen=True)
class CalibrationUnit:
    """Plain-data work unit: one task of one world, every reach radius.

    Attributes:
        world_id: :attr:`~.candidates.CandidateWorld.id`.
        scenario_yaml: ``dump_scenario`` of the world (its radius is never read: each radius
            is the planners' own, :func:`baseline_at_radius`).
        task: The task.
        radii: The baselines' reach radii (m).
        velocity: Base speed (m/s).
        psi: :data:`PSI_KINDS`.
        gt_trials: Oracle Psi: trials per region cell.
        gt_cutoff: Oracle Psi: cells farther than this from the target are 0 (m).
        checkpoint: FCN Psi: the checkpoint.
    """

    world_id: str
    scenario_yaml: str
    task: TaskSpec
    radii: tuple[float, ...]
    velocity: float
    psi: str
    gt_trials: int = 0
    gt_cutoff: float = 0.0
    checkpoint: CheckpointRef | None = None

    def __post_init__(self) -> None:
        if self.psi not in PSI_KINDS:
            raise ValueError(f"psi must be one of {PSI_KINDS}, got {self.psi!r}")
        if self.psi == "oracle" and self.gt_trials < 1:
            raise ValueError("oracle Psi needs gt_trials >= 1")
        if self.psi == "fcn" and self.checkpoint is None:
            raise ValueError("FCN Psi needs a checkpoint")


def run_calibration_unit(unit: CalibrationUnit) -> list[tuple[str, dict]]:
    """Worker entry point: ``[(record key, CalibrationRecord JSON)]``, one per radius."""
    t0 = time.perf_counter()
    task = unit.task
    context = Context.get(unit.scenario_yaml, task.environment_json, unit.checkpoint)
    geometry = LocationGeometry(context.world, task.target_map())
    evaluator: FeasibilityEvaluator | None = None
    if unit.psi == "oracle":
        labels = region_ground_truth(task, context, geometry, unit.gt_trials, unit.gt_cutoff)
        evaluator = FixedEvaluator(label_heatmaps(task, geometry, labels))
    elif unit.psi == "fcn":
        evaluator = context.fcn_evaluator()
    side_fea = side_feasibility(task, geometry, evaluator) if evaluator is not None else {}
    psi_s = time.perf_counter() - t0
    uniform = context.uniform_evaluator()
    task_planner = TaskPlanner()
    runs = []
    for radius in unit.radii:
        petlon = run_task(baseline_at_radius("petlon", radius, unit.velocity), task, context,
                          evaluator=uniform, task_planner=task_planner)
        dvh = (run_task(baseline_at_radius("dvh", radius, unit.velocity), task, context,
                        evaluator=evaluator, task_planner=task_planner)
               if evaluator is not None else None)
        runs.append((float(radius), petlon, dvh))
    unit_s = round(time.perf_counter() - t0, 3)
    return [(record_key(unit.world_id, unit.psi, task.index, radius),
             CalibrationRecord(task.index, task.env_index, radius, unit.psi, petlon, dvh,
                               side_fea, unit_s, round(psi_s, 3)).to_json())
            for radius, petlon, dvh in runs]

"""The scale study's unit of work: one whole-table task, every n, capacity and method.

For task ``k`` (:func:`~grop_drake.evaluation.table_tasks.make_table_task`; the targets of
``n`` are the first ``n`` of one draw, so the tasks are nested in ``n``) every open-loop
method plans with ``search="optimize"`` (anytime budget ``plan_time_limit``) and the plan is
executed with the task's execution seed (the same landing noise for every method: paired).
GROP is also planned with ``search="enumerate"`` where that is affordable
(:data:`ENUMERATE_UP_TO` objects, unlimited capacity) for the planning-cost curve.

Work units are plain data (:class:`ScaleUnit`) so that they cross process boundaries; the
records are plain dicts.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from grop_drake.evaluation.methods import METHODS, select_psi
from grop_drake.evaluation.table_tasks import make_table_task
from grop_drake.fileio import json_safe
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import FcnEvaluator, UniformEvaluator
from grop_drake.planning.execution import execute_plan
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.planning.reachability import IrmEvaluator
from grop_drake.task_planning import Location, TaskDescription
from grop_drake.trials.judge import KINEMATIC, Judge
from grop_drake.trials.trial import TrialWorld
from grop_drake.world.scenario_io import scenario_from_yaml

#: GROP is also planned by enumeration up to this many objects (5: 3,840 plans).
ENUMERATE_UP_TO = 5

__all__ = ["ENUMERATE_UP_TO", "ScaleUnit", "run_scale_records", "run_scale_unit", "scale_key"]


@dataclass(frozen=True)
class ScaleUnit:
    """One task of the scale study.

    Attributes:
        scenario_yaml: ``dump_scenario(scenario)``.
        checkpoint: Path of the FCN checkpoint.
        seed: Root seed of the table tasks.
        index: Task index ``k``.
        sizes: The numbers of objects ``n``.
        capacities: The capacities (None: unlimited).
        methods: Method names.
        plan_time_limit: The optimiser's budget (s).
        judge: Who decides every unload (:mod:`grop_drake.trials.judge`).
    """

    scenario_yaml: str
    checkpoint: str
    seed: int
    index: int
    sizes: tuple[int, ...]
    capacities: tuple[int | None, ...]
    methods: tuple[str, ...]
    plan_time_limit: float
    judge: Judge = KINEMATIC


def scale_key(index: int) -> str:
    """The result-store key of task ``index``'s records."""
    return f"scale/{int(index)}"


def run_scale_records(unit: ScaleUnit) -> list[tuple[str, dict]]:
    """Worker entry point for a result store: ``[(scale_key(k), {"records": [...]})]``."""
    return [(scale_key(unit.index), {"records": json_safe(run_scale_unit(unit))})]


def run_scale_unit(unit: ScaleUnit) -> list[dict]:
    """Plans and executes task ``unit.index`` for every (n, K, method); one record each."""

    # (Drake's log level comes from the parent: grop_drake.parallel's worker initializer.)
    scenario = scenario_from_yaml(unit.scenario_yaml)
    cost_model = CostModel.from_scenario(scenario)
    records = []
    tasks = {n: make_table_task(scenario, n, unit.seed, unit.index) for n in unit.sizes}
    env = tasks[unit.sizes[0]].environment
    world = TrialWorld(scenario, env)
    fcn = FcnEvaluator.from_checkpoint(CheckpointRef.from_path(unit.checkpoint), scenario, env)
    uniform = UniformEvaluator(1.0, fcn.image_geometry)
    irm = IrmEvaluator(world)
    for n in unit.sizes:
        tt = tasks[n]
        fcn.clear()
        t0 = time.perf_counter()
        fcn.heatmaps(list(tt.targets.values()))
        heatmaps_s = time.perf_counter() - t0
        geometry = LocationGeometry(world, tt.targets)
        # Regions are cached on the world: build them untimed, so that no method or search
        # pays for them by being first.
        for name in tt.targets:
            for side in TaskDescription.for_targets(()).sides:
                geometry.region(Location.near(name, side))
        for capacity in unit.capacities:
            task = TaskDescription.for_targets(tuple(tt.targets), capacity)
            for name in unit.methods:
                m = METHODS[name]
                evaluator = select_psi(m, learned=fcn, uniform=uniform, irm=irm)
                searches = ["optimize"]
                if name == "grop" and n <= ENUMERATE_UP_TO and capacity is None:
                    searches.append("enumerate")
                for search in searches:
                    config = m.planner.replace(search=search,
                                                        plan_time_limit=unit.plan_time_limit)
                    t0 = time.perf_counter()
                    result = Grop(evaluator, cost_model, config, tt.plan_seed).plan(task,
                                                                                   geometry)
                    planning_s = time.perf_counter() - t0
                    record = {"task": unit.index, "n": n, "capacity": capacity,
                              "method": name, "search": search, "planning_s": planning_s,
                              "heatmaps_s": heatmaps_s, "U": result.ranked[0].U,
                              "objective": result.ranked[0].objective,
                              "num_plans_scored": len(result.ranked)}
                    if result.search is not None:
                        record.update(first_plan_s=result.search.first_plan_s,
                                      proved=result.search.proved,
                                      bound=result.search.bound)
                    if search == "optimize":
                        ex = execute_plan(world, result, tt.exec_seed, judge=unit.judge)
                        record.update(completion=ex.completion_rate,
                                      execution_s=ex.total_time, judge=unit.judge.name)
                        if unit.judge.reports_kinematic:
                            unloads = ex.unloads
                            record["kinematic_completion"] = (
                                sum(bool(a.kinematic_success) for a in unloads) / len(unloads)
                                if unloads else 0.0)
                    records.append(record)
    return records

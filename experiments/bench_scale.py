"""Planning at the scale of a whole table: ``bench_planning --num_objects N --capacity K``.

For ``--tasks`` whole-table tasks (:mod:`grop_drake.evaluation.table_tasks`, bench seed
namespace ``--seed``) every open-loop method plans with ``search="optimize"`` and the anytime
budget ``--plan_time_limit``; per method it reports

* ``median_s``, ``p95_s``: wall time of the planning call (heatmaps already computed:
  ``heatmaps_s`` reports them, all targets of a task in one batch);
* ``first_plan_median_s``, ``first_plan_p95_s``: seconds from the start of the search
  (grounding included) to its first plan;
* ``optimal``: the fraction of tasks whose plan is the enumerated optimum (same objective
  within the scaling error) where enumeration is run (``n <= 5`` unlimited, ``n <= 4`` with a
  capacity), else the fraction proven optimal within the budget;
* ``gap``, ``gap_median``: the largest and the median relative shortfall of the objective
  (U, -C or F) against the reference: enumeration where it is run, else the best of the
  budgeted run and one of ``--reference_time_limit`` seconds (60 by default; the exact solver
  proves its optimum there where it applies); ``reference_proved``: the fraction of
  references proven optimal;
* ``proof_median_s``: the median seconds of the runs that proved their plan optimal (None:
  none did); ``solver``: which search ran (``set_partition`` or ``clingo``, the most frequent).

``solvers`` holds the same per method for every search of ``--solvers`` on the same tasks
(``optimize``: the exact solver where it applies, clingo elsewhere; ``clingo``: clingo's
anytime optimisation everywhere), so the two stand side by side; ``methods`` is the first
search's.
"""

from __future__ import annotations

import json
import math
import statistics
import time

import numpy as np

from grop_drake.evaluation.methods import METHODS, Psi, select_psi
from grop_drake.planning.reachability import IrmEvaluator

#: The open-loop methods.
SCALE_METHODS = [n for n, m in METHODS.items() if not m.closed_loop and m.psi is not Psi.ORACLE
                 and not m.planner.calibrated_fea]  # as bench_planning.BENCH_METHODS


def enumeration_is_run(n: int, capacity: int | None) -> bool:
    """Whether the reference is enumeration (5 objects: 3,840 plans; with capacity 4: 2,688)."""
    return n <= 5 if capacity is None else n <= 4


def _p95(values) -> float:
    return float(np.percentile(np.asarray(values, dtype=float), 95))


def _gap(value: float, reference: float) -> float:
    if value >= reference:
        return 0.0
    return (reference - value) / max(abs(reference), 1e-9)


#: The optimising searches the bench can put side by side (``PlannerConfig.search``).
SOLVERS = ("optimize", "clingo")


def run_scale_bench(scenario, checkpoint, n: int, capacity: int | None, tasks: int, seed: int,
                    plan_time_limit: float, reference_time_limit: float,
                    methods=SCALE_METHODS, log=print, solvers=("optimize",)) -> dict:
    """The per-method summary of each search in ``solvers`` (see the module docstring)."""
    from grop_drake.evaluation.table_tasks import make_table_task
    from grop_drake.planning.costs import CostModel
    from grop_drake.planning.evaluators import FcnEvaluator, UniformEvaluator
    from grop_drake.planning.grop import Grop
    from grop_drake.planning.locations import LocationGeometry
    from grop_drake.task_planning import TaskDescription
    from grop_drake.trials.trial import TrialWorld

    cost_model = CostModel.from_scenario(scenario)
    enumerate_ = enumeration_is_run(n, capacity)
    rows = {(solver, m): {"times": [], "first": [], "optimal": [], "gap": [], "ref_proved": [],
                          "proved": [], "solver": []} for solver in solvers for m in methods}
    heatmap_s = []
    for k in range(tasks):
        tt = make_table_task(scenario, n, seed, k)
        world = TrialWorld(scenario, tt.environment)
        fcn = FcnEvaluator.from_checkpoint(checkpoint, scenario, tt.environment)
        uniform = UniformEvaluator(1.0, fcn.image_geometry)
        irm = IrmEvaluator(world)
        points = list(tt.targets.values())
        fcn.heatmaps(points[:1])  # warm-up: VTK's first render, torch's first forward
        fcn.clear()
        t0 = time.perf_counter()
        fcn.heatmaps(points)
        heatmap_s.append(time.perf_counter() - t0)
        task = TaskDescription.for_targets(tuple(tt.targets), capacity)
        geometry = LocationGeometry(world, tt.targets)
        for name in methods:
            m = METHODS[name]
            evaluator = select_psi(m, learned=fcn, uniform=uniform, irm=irm)
            runs = {}
            for solver in solvers:  # the same task, weights and seed for every search
                config = m.planner.replace(search=solver, plan_time_limit=plan_time_limit)
                t0 = time.perf_counter()
                result = Grop(evaluator, cost_model, config, tt.plan_seed).plan(task, geometry)
                runs[solver] = (time.perf_counter() - t0, result)
            best = max(r.ranked[0].objective for _, r in runs.values())
            if enumerate_:
                ref = Grop(evaluator, cost_model, m.planner,
                           tt.plan_seed).plan(task, geometry).ranked[0].objective
                ref_proved = True
            else:
                long = Grop(evaluator, cost_model,
                            m.planner.replace(search="optimize",
                                              plan_time_limit=reference_time_limit),
                            tt.plan_seed).plan(task, geometry)
                ref = max(best, long.ranked[0].objective)
                ref_proved = long.search.proved
            for solver, (seconds, result) in runs.items():
                row = rows[(solver, name)]
                value = result.ranked[0].objective
                row["times"].append(seconds)
                row["first"].append(result.search.first_plan_s)
                row["proved"].append(result.search.proved)
                row["solver"].append(result.search.solver)
                row["optimal"].append(value >= ref - result.search.scaling_error if enumerate_
                                      else result.search.proved)
                row["ref_proved"].append(ref_proved)
                row["gap"].append(_gap(value, ref))
                log(f"task {k} {name:<13} {solver:<8} {seconds:7.3f} s  first "
                    f"{row['first'][-1]:.3f} s  objective {value:10.4f}  reference "
                    f"{ref:10.4f}  proved {result.search.proved} ({result.search.solver})")
    by_solver = {solver: {name: _summary(rows[(solver, name)]) for name in methods}
                 for solver in solvers}
    return {"num_objects": n, "capacity": capacity, "tasks": tasks,
            "plan_time_limit": plan_time_limit,
            "reference": "enumeration" if enumerate_ else
            f"optimize {reference_time_limit:g} s",
            "heatmaps_median_s": statistics.median(heatmap_s), "heatmaps_p95_s": _p95(heatmap_s),
            "methods": by_solver[solvers[0]], "solvers": by_solver}


def _summary(row: dict) -> dict:
    proofs = [t for t, p in zip(row["times"], row["proved"], strict=True) if p]
    return {"median_s": statistics.median(row["times"]), "p95_s": _p95(row["times"]),
            "first_plan_median_s": statistics.median(row["first"]),
            "first_plan_p95_s": _p95(row["first"]),
            "optimal": float(np.mean(row["optimal"])),
            "proved": float(np.mean(row["proved"])),
            "proof_median_s": statistics.median(proofs) if proofs else None,
            "gap": float(max(row["gap"])),
            "gap_median": float(statistics.median(row["gap"])),
            "reference_proved": float(np.mean(row["ref_proved"])),
            "solver": max(set(row["solver"]), key=row["solver"].count)}


def format_summary(summary: dict) -> str:
    """The summary as a text table."""
    cap = summary["capacity"] if summary["capacity"] is not None else "inf"
    lines = [f"n = {summary['num_objects']}, K = {cap}, {summary['tasks']} tasks, budget "
             f"{summary['plan_time_limit']:g} s, reference {summary['reference']}; heatmaps "
             f"(all targets, one batch) median {summary['heatmaps_median_s']:.3f} s, p95 "
             f"{summary['heatmaps_p95_s']:.3f} s",
             f"{'method':<13} {'search':<8} {'solver':<13} {'median_s':>9} {'p95_s':>7} "
             f"{'first_p95':>9} {'optimal':>8} {'gap':>8} {'gap_med':>8}"]
    for solver, methods in summary["solvers"].items():
        for name, r in methods.items():
            lines.append(f"{name:<13} {solver:<8} {r['solver']:<13} {r['median_s']:9.3f} "
                         f"{r['p95_s']:7.3f} {r['first_plan_p95_s']:9.3f} {r['optimal']:8.2f} "
                         f"{r['gap']:8.4f} {r['gap_median']:8.4f}")
    return "\n".join(lines)


def print_summary(summary: dict, as_json: bool) -> None:
    if not as_json:
        print(format_summary(summary))
    print(json.dumps(summary, default=lambda v: None if v is None or math.isnan(v) else v))

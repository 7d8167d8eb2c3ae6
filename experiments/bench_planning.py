"""Planning time of GROP and each baseline on a three-object task (48 task plans).

    python -m experiments.bench_planning [--json] [--repeats N] [--checkpoint PATH]
    python -m experiments.bench_planning --num_objects N [--capacity K] [--tasks T]
        [--plan_time_limit S] [--reference_time_limit S] [--solvers optimize,clingo] [--json]

With ``--num_objects`` it benchmarks the optimising search on whole-table tasks instead
(:mod:`experiments.bench_scale`: per method ``median_s``, ``p95_s``, ``optimal``, ``gap``,
``proof_median_s``; under ``solvers`` the same for the exact solver and clingo side by side).

Each repeat builds a fresh planner and a fresh Navigator (no cached distance fields, no cached
nominal unloads), so it measures a whole planning call. Two medians per method:

* ``median_s``: excluding the one-off per-target work of Psi (render IM^y + FCN forward),
  i.e. with the evaluator's per-target heatmaps already cached;
* ``median_incl_fcn_s``: including it (a fresh evaluator cache each repeat; the renderer's
  diagram, built once per environment, is reported separately as ``renderer_build_s``).

The text output also shows where GROP's time goes (per-phase timers and the top cProfile
entries of one call). ``--json`` prints one JSON object whose ``median_s`` maps every method
(``grop``, ``grop_sharp``, ``petlon``, ``dvh``, ``satisficing``, ``fcn_planning``) to
seconds.
"""

from __future__ import annotations

import cProfile
import io
import json
import pstats
import statistics
import time

from grop_drake.cli import (
    ArgumentParser,
    add_scenario_arguments,
    name_list,
    plan_seconds,
    positive_float,
    positive_int,
    run_main,
    scenario_from_args,
    seed_int,
)
from grop_drake.evaluation.methods import METHODS, Psi, select_psi
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import FcnEvaluator, UniformEvaluator
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry

#: The open-loop methods whose planning time is measured.
#: (Not ``grop_calibrated``: it needs a checkpoint calibrated for the world, and it plans in
#: ``grop_sharp``'s time -- the calibration is one interpolation per (target, side).)
BENCH_METHODS = [n for n, m in METHODS.items() if not m.closed_loop and m.psi is not Psi.ORACLE
                 and not m.planner.calibrated_fea]


def build_parser() -> ArgumentParser:
    from grop_drake.demo import DEFAULT_ENV_SEED, DEFAULT_TARGETS

    parser = ArgumentParser("python -m experiments.bench_planning", __doc__)
    add_scenario_arguments(parser)
    parser.add_argument("--checkpoint", default=None,
                        help="FCN checkpoint (default: the shipped fcn_small.pt)")
    parser.add_argument("--seed", type=seed_int, default=0, help="planner seed")
    parser.add_argument("--env_seed", type=seed_int, default=DEFAULT_ENV_SEED)
    parser.add_argument("--targets", default=DEFAULT_TARGETS,
                        help="'x,y;x,y;x,y' offsets from the table's centre")
    parser.add_argument("--repeats", type=positive_int, default=10)
    parser.add_argument("--json", action="store_true", help="print only the JSON summary")
    scale = parser.add_argument_group("whole-table tasks (the optimising search)")
    scale.add_argument("--num_objects", type=positive_int, default=None,
                       help="place settings per task (1..16); selects the whole-table bench")
    scale.add_argument("--capacity", type=positive_int, default=None,
                       help="objects the robot carries at a time (default: unlimited)")
    scale.add_argument("--tasks", type=positive_int, default=5, help="whole-table tasks")
    scale.add_argument("--plan_time_limit", type=plan_seconds, default=2.0,
                       help="the optimiser's anytime budget (s)")
    scale.add_argument("--reference_time_limit", type=positive_float, default=60.0,
                       help="budget of the reference run where enumeration is not run (s)")
    scale.add_argument("--methods", type=name_list(BENCH_METHODS), default=list(BENCH_METHODS),
                       help="comma-separated methods")
    scale.add_argument("--solvers", type=name_list(["optimize", "clingo"]),
                       default=["optimize", "clingo"],
                       help="the searches side by side on the same tasks: optimize (the exact "
                            "solver where it applies) and clingo (its anytime optimisation)")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return run_main(lambda: _run(args))


def _run(args) -> int:
    from grop_drake.cli import quiet_drake_logging
    from grop_drake.demo import parse_targets
    from grop_drake.learning.checkpoint import CheckpointRef
    from grop_drake.planning.reachability import IrmEvaluator
    from grop_drake.task_planning import TaskDescription
    from grop_drake.trials.trial import TrialWorld
    from grop_drake.world.navigation import Navigator
    from grop_drake.world.scene import make_environment

    quiet_drake_logging()
    scenario = scenario_from_args(args)
    checkpoint = CheckpointRef.resolve(args.checkpoint, scenario)
    if args.num_objects is not None:
        from experiments.bench_scale import print_summary, run_scale_bench

        summary = run_scale_bench(scenario, checkpoint, args.num_objects, args.capacity,
                                  args.tasks, args.seed, args.plan_time_limit,
                                  args.reference_time_limit, methods=args.methods,
                                  log=(lambda *_: None) if args.json else print,
                                  solvers=tuple(args.solvers))
        print_summary(summary, args.json)
        return 0
    env = make_environment(scenario, args.env_seed)
    targets = parse_targets(args.targets, env.table)
    world = TrialWorld(scenario, env)
    start = time.perf_counter()
    evaluator = FcnEvaluator.from_checkpoint(checkpoint, scenario, env)
    uniform = UniformEvaluator(1.0, evaluator.image_geometry)
    irm = IrmEvaluator(world)
    renderer_build = time.perf_counter() - start
    task = TaskDescription.for_targets(tuple(targets))
    cost_model = CostModel.from_scenario(scenario)
    for t in targets.values():  # warm-up: VTK's first render, torch's first forward
        evaluator.heatmap(t)

    def run(method: str, fresh_heatmaps: bool):
        if fresh_heatmaps:
            evaluator.clear()
            irm.clear()
        geometry = LocationGeometry(world, targets, navigator=Navigator(world.occupancy))
        world.region_cache.clear()  # a whole planning call, regions included
        m = METHODS[method]
        psi = select_psi(m, learned=evaluator, uniform=uniform, irm=irm)
        planner = Grop(psi, cost_model, m.planner,
                       args.seed)
        t0 = time.perf_counter()
        result = planner.plan(task, geometry)
        return time.perf_counter() - t0, result

    excl, incl, phases, plans = {}, {}, {}, {}
    for method in BENCH_METHODS:
        run(method, False)
        times = [run(method, False) for _ in range(args.repeats)]
        excl[method] = statistics.median(t for t, _ in times)
        phases[method] = {k: statistics.median(r.timings[k] for _, r in times)
                          for k in times[0][1].timings}
        plans[method] = len(times[0][1].ranked)
        incl[method] = statistics.median(run(method, True)[0] for _ in range(args.repeats))
    for t in targets.values():
        evaluator.heatmap(t)

    summary = {"median_s": excl, "median_incl_fcn_s": incl, "renderer_build_s": renderer_build,
               "num_plans": plans["grop"], "repeats": args.repeats}
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"{env}, {len(targets)} targets, {plans['grop']} task plans, "
          f"{args.repeats} repeats; renderer + checkpoint load {renderer_build:.3f} s (once)")
    print(f"{'method':<16} {'median excl. FCN':>17} {'incl. FCN':>10}   phases (median s)")
    for method in BENCH_METHODS:
        ph = phases[method]
        print(f"{method:<16} {excl[method]:17.4f} {incl[method]:10.4f}   "
              + " ".join(f"{k}={ph[k]:.4f}" for k in ("task_planning", "evaluation", "scoring",
                                                      "motion")))
    profile = cProfile.Profile()
    profile.enable()
    run("grop", False)
    profile.disable()
    text = io.StringIO()
    pstats.Stats(profile, stream=text).sort_stats("cumulative").print_stats(18)
    print("\ncProfile of one GROP call (cumulative):")
    print("\n".join(line for line in text.getvalue().splitlines()[6:] if line.strip()))
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

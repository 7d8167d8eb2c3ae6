"""GROP demo: plan and execute a three-object dinner-table task, save the episode.

    python -m grop_drake.demo --out demo_out
    python -m grop_drake.demo --out run --checkpoint run/model.pt --env_seed 7 --seed 3 \
        --method petlon --targets "-1.2,-0.35;0,0.35;1.2,-0.3" --overwrite
    python -m grop_drake.demo --out table --targets 16 --capacity 4     # the whole table

Plans with GROP (or another method, ``--method``) on a default scene (environment
``--env_seed``; three place settings given relative to the banquet table's centre, so they
follow the table wherever the scenario puts it), prints the ranked task plans with F, C and
U and the executed outcome -- by default p* executed by the simulated station (the
PlanExecutor drives the base and the arm, the objects are released and land under physics;
``--execution kinematic`` replays the kinematic trial model instead) -- and writes
``episode.html`` (Meshcat recording), ``episode.png``
(top-down figure) and ``summary.json`` into ``--out`` (a new or empty folder, or
``--overwrite``). A plan whose utility is not finite (some unload has no reachable goal) is
never executed: the demo says so and exits with status 2.

``--targets N`` (a count) sets N place settings at distinct seats (up to the table's 16;
:func:`grop_drake.evaluation.table_tasks.table_targets` seeded by ``--env_seed``);
``--capacity K`` makes the robot carry at most K objects per trip from the loading table.
``--search auto`` (default) scores every task plan (Algorithm 1 as written) for up to
:data:`MAX_TARGETS` targets without a capacity and lets clingo optimise the same objective
beyond (``optimize``, anytime within ``--plan_time_limit`` seconds).
"""

from __future__ import annotations

import math
import sys

import numpy as np
from pydrake.geometry import StartMeshcat

from grop_drake.cli import (
    ArgumentParser,
    UserError,
    add_output_arguments,
    add_quiet_argument,
    add_scenario_arguments,
    claim_output,
    non_negative_float,
    non_negative_int,
    plan_seconds,
    positive_int,
    quiet_drake_logging,
    run_main,
    scenario_from_args,
    seed_int,
)
from grop_drake.evaluation.methods import METHODS, Psi, get_method
from grop_drake.evaluation.table_tasks import table_targets
from grop_drake.evaluation.tasks import TaskError
from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.fileio import FolderLock, write_json
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.planning.config import PAPER_R
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import FcnEvaluator, GroundTruthEvaluator, UniformEvaluator
from grop_drake.planning.execution import execute_plan
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.planning.reachability import IrmEvaluator
from grop_drake.task_planning import TaskDescription
from grop_drake.trials.trial import TrialWorld, check_scenario_world
from grop_drake.visualization.episode import replay_episode, save_top_down_png
from grop_drake.visualization.simulated import record_simulated_episode
from grop_drake.world.scene import make_environment
from grop_drake.world.tables import table_geometry

__all__ = ["DEFAULT_ENV_SEED", "DEFAULT_TARGETS", "MAX_EXPLICIT_TARGETS", "MAX_TARGETS",
           "build_parser", "main", "parse_targets"]

#: Default targets, as offsets (m) from the banquet table's centre: three place settings,
#: alternating near the south and north edges.
DEFAULT_TARGETS = "-1.2,-0.1;0.0,0.1;1.2,-0.05"
DEFAULT_ENV_SEED = 5
#: Most targets a demo task may have: n targets have n! 2^n task plans (5: 3,840).
MAX_TARGETS = 5
#: Most explicit ``--targets`` offsets (three tables' worth of place settings: the largest
#: whole-table task the optimising search is meant for).
MAX_EXPLICIT_TARGETS = 48


def parse_targets(text: str, table, max_targets: int | None = MAX_TARGETS
                  ) -> dict[str, np.ndarray]:
    """``"x,y;x,y;..."`` offsets from the table's centre -> target name -> world [x, y, z].

    Raises:
        UserError: unparsable, too many, or off the table.
    """
    out = {}
    for i, part in enumerate(p for p in text.split(";") if p.strip()):
        try:
            v = np.array([float(x) for x in part.split(",")])
        except ValueError:
            raise UserError(f"--targets: cannot parse {part!r} (want x,y;x,y;...)") from None
        if v.shape != (2,) or not np.all(np.isfinite(v)):
            raise UserError(f"--targets: {part!r} must be two finite numbers x,y")
        t = np.array([table.center[0] + v[0], table.center[1] + v[1], table.top_z])
        if not table.contains_xy(t):
            raise UserError(f"--targets: {part!r} is off the table ({table.size[0]:g} x "
                            f"{table.size[1]:g} m; offsets are from its centre)")
        out[f"t{i + 1}"] = t
    if not out:
        raise UserError("--targets: no target given")
    if max_targets is not None and len(out) > max_targets:
        if max_targets >= MAX_EXPLICIT_TARGETS:
            raise UserError(f"--targets: at most {max_targets} targets ({len(out)} given)")
        raise UserError(f"--targets: at most {max_targets} targets ({len(out)} given: "
                        f"{math.factorial(len(out)) * 2 ** len(out):,} task plans to "
                        f"enumerate; --search optimize plans more)")
    return out


def _targets(args, scenario, env) -> dict[str, np.ndarray]:
    """``--targets``: a count of place settings at distinct seats, or explicit offsets."""
    text = args.targets.strip()
    if text.isdigit():

        try:
            return table_targets(scenario, env, int(text), args.env_seed)
        except TaskError as err:
            raise UserError(f"--targets: {err}") from None
    return parse_targets(text, env.table, max_targets=MAX_EXPLICIT_TARGETS)


def _open_loop_methods() -> list[str]:

    return [n for n, m in METHODS.items() if not m.closed_loop and m.psi is not Psi.ORACLE]


def build_parser() -> ArgumentParser:
    """The demo's command line."""
    parser = ArgumentParser("python -m grop_drake.demo", __doc__)
    add_scenario_arguments(parser)
    parser.add_argument("--checkpoint", default=None,
                        help="FCN checkpoint (default: the shipped fcn_small.pt)")
    parser.add_argument("--seed", type=seed_int, default=0,
                        help="planning and execution seed")
    parser.add_argument("--env_seed", type=seed_int, default=DEFAULT_ENV_SEED,
                        help="environment (chair layout) seed")
    parser.add_argument("--targets", default=DEFAULT_TARGETS,
                        help="unloading targets 'x,y;x,y;...', offsets (m) from the banquet "
                             "table's centre")
    parser.add_argument("--method", default="grop", choices=_open_loop_methods(),
                        help="planner")
    parser.add_argument("--R", type=non_negative_float, default=None,
                        help="success bonus R of U = R*F - C, in seconds of execution time "
                             f"(default: the method's, {PAPER_R:g} s for grop)")
    parser.add_argument("--capacity", type=positive_int, default=None,
                        help="objects carried per trip (default: unlimited)")
    parser.add_argument("--search", default="auto",
                        choices=("auto", "enumerate", "optimize", "clingo"),
                        help="score every task plan (enumerate), optimise (the exact solver "
                             "where it applies, else clingo), or clingo's anytime optimisation "
                             f"alone (auto: enumerate up to {MAX_TARGETS} targets without a "
                             f"capacity, else optimize)")
    parser.add_argument("--plan_time_limit", type=plan_seconds, default=2.0,
                        help="the optimising search's anytime budget (s)")
    add_output_arguments(parser, help_out="output folder", default="demo_out", resume=False)
    parser.add_argument("--ground_truth_trials", type=non_negative_int, default=0,
                        help="if > 0, use Monte-Carlo ground-truth heatmaps with this many "
                             "trials per cell instead of the FCN (an oracle Psi)")
    parser.add_argument("--execution", choices=("simulated", "kinematic"), default="simulated",
                        help="execute p* in the simulated station (physics; recorded with "
                             "MeshcatVisualizer) or replay the kinematic trial model")
    parser.add_argument("--top", type=positive_int, default=10, help="ranked plans to print")
    parser.add_argument("--no_html", action="store_true", help="skip the Meshcat replay")
    add_quiet_argument(parser)
    return parser


def main(argv=None) -> int:
    """Runs the demo; returns the exit status (2 for a user mistake or no feasible plan)."""
    args = build_parser().parse_args(argv)
    return run_main(lambda: _locked_run(args))


def _locked_run(args) -> int:
    """The demo holding ``--out``'s lock from before it is claimed to the last file written,
    so a second demo into the same folder is refused instead of mixing into it."""
    with FolderLock(args.out):
        return _run(args)


def _run(args) -> int:
    quiet_drake_logging(args.verbose)

    scenario = scenario_from_args(args)
    check_scenario_world(scenario)
    env = make_environment(scenario, args.env_seed)
    targets = _targets(args, scenario, env)
    search = args.search
    if search == "auto":
        search = ("enumerate" if len(targets) <= MAX_TARGETS and args.capacity is None
                  else "optimize")
    if search == "enumerate" and len(targets) > MAX_TARGETS:
        n = len(targets)
        raise UserError(f"--targets: at most {MAX_TARGETS} targets ({n} given: "
                        f"{math.factorial(n) * 2 ** n:,} task plans to enumerate; --search "
                        f"optimize plans more)")
    method = get_method(args.method)
    image_geometry, grid = geometry_from_scenario(scenario)
    world = TrialWorld(scenario, env)
    if method.psi is Psi.UNIFORM:
        evaluator = UniformEvaluator(1.0, image_geometry)
    elif method.psi is Psi.IRM:

        evaluator = IrmEvaluator(world)
    elif args.ground_truth_trials > 0:
        evaluator = GroundTruthEvaluator(world, args.ground_truth_trials, seed=args.seed)
    else:
        checkpoint = CheckpointRef.resolve(args.checkpoint, scenario)
        evaluator = FcnEvaluator.from_checkpoint(checkpoint, scenario, env)
        mismatch = checkpoint.scenario_mismatch(scenario)
        if mismatch:
            print(mismatch, file=sys.stderr)
    out = claim_output(args.out, args)
    geometry = LocationGeometry(world, targets)
    task = TaskDescription.for_targets(tuple(targets), args.capacity)
    config = method.planner if args.R is None else method.planner.replace(R=args.R)
    if search != "enumerate":
        config = config.replace(search=search, plan_time_limit=args.plan_time_limit)
    planner = Grop(evaluator, CostModel.from_scenario(scenario), config, args.seed)
    print(env, "| targets:", {k: np.round(v[:2], 2).tolist() for k, v in targets.items()})
    print(planner)

    result = planner.plan(task, geometry)
    print(result.table(args.top))
    print("Fea^t per (target, side):",
          ", ".join(f"{t}/{s}={f:.3f}" for (t, s), f in sorted(result.side_feasibility.items())))
    t = result.timings
    print(f"planning: {t['total']:.3f} s ({t['feasibility']:.3f} s computing heatmaps, "
          f"{t['total_excl_feasibility']:.3f} s without)")
    if result.search is not None:
        r = result.search
        print(f"optimising search ({r.solver}): {r.num_found} improving plans, first after "
              f"{r.first_plan_s:.3f} s, {'proven optimal' if r.proved else 'not proven'}; "
              f"objective <= {r.bound:.3f} (scaling error {r.scaling_error:.2g})")
    if not result.is_feasible:
        raise UserError(f"no feasible plan: {', '.join(result.infeasible_pairs())} cannot be "
                        f"reached from the start (move the targets or the robot's start)")
    print("p* =", result.best)

    # The plan is kept before anything is executed: an interrupted execution loses nothing.
    write_json(out / "plan.json", _plan_json(result, args, config, search))
    print("wrote", out / "plan.json")
    execution = execute_plan(world, result, args.seed)
    print("kinematic execution:", execution)
    seats, simulated = execution.seats, None
    if args.execution == "simulated":
        meshcat = None
        if not args.no_html:
            meshcat = StartMeshcat()
        simulated, html = record_simulated_episode(
            scenario, env, result, meshcat, None if args.no_html else out / "episode.html",
            seed=args.seed, on_step=_ProgressLine(result))
        seats = simulated.seats
        print("simulated (closed loop):", simulated, "| seats", seats,
              "| robot-world contacts:", ", ".join(simulated.contacts) or "none")
        if html is not None:
            print("wrote", html)
    else:
        print(execution.table())

    done = sum(seats.values())
    # The time the seats took: simulated seconds under physics, the trial model's cost else.
    seconds = simulated.sim_time if simulated is not None else execution.total_time
    title = (f"{args.method} ({args.execution}): {done}/{len(seats)} seats set, "
             f"{execution.nav_distance:.1f} m planned, {seconds:.1f} s")
    png = save_top_down_png(out / "episode.png", env, execution, result, grid, world.occupancy,
                            title=title, targets=targets,
                            loading_table=table_geometry(scenario, scenario.loading_table))
    print("wrote", png)
    if args.execution == "kinematic" and not args.no_html:
        html = replay_episode(scenario, env, execution, result, StartMeshcat(),
                              out / "episode.html", x_init=world.start)
        print("wrote", html)
    summary = {
        "method": args.method, "R": config.R, "seed": args.seed, "env_seed": args.env_seed,
        "evaluator": repr(evaluator),
        "targets": {k: v.tolist() for k, v in targets.items()},
        "num_plans": len(result.ranked), "capacity": args.capacity, "search": search,
        "optimizer": result.search.to_json() if result.search is not None else None,
        "best": {"index": result.best_plan.index, "F": result.best_plan.F,
                 "C": result.best_plan.C, "U": result.best_plan.U,
                 "unloads": result.best_plan.summary()},
        "execution": args.execution,
        "completion_rate": done / len(seats) if seats else 1.0, "seats": seats,
        "kinematic_seats": execution.seats,
        "simulated": None if simulated is None else {
            "sim_time_s": simulated.sim_time, "wall_time_s": simulated.wall_time,
            "cpu_time_s": simulated.cpu_time, "contacts": list(simulated.contacts),
            "placements": {p.target_name: {"status": p.status, "reason": p.reason,
                                           "error_m": p.error if np.isfinite(p.error) else None,
                                           "contacts": list(p.contacts)}
                           for p in simulated.placements}},
        "total_time_s": execution.total_time, "nav_distance_m": execution.nav_distance,
        "planning_s": dict(result.timings),
    }
    write_json(out / "summary.json", summary)
    return 0


def _plan_json(result, args, config, search) -> dict:
    """p* as the demo saves it before executing."""
    best = result.best_plan
    return {"method": args.method, "R": config.R, "seed": args.seed, "env_seed": args.env_seed,
            "search": search, "F": best.F, "C": best.C, "U": best.U,
            "pairs": [{"manipulate": repr(ps.pair.manipulate),
                       "goal": None if ps.goal is None else np.asarray(ps.goal).tolist(),
                       "feasibility": ps.feasibility, "cost_s": ps.cost}
                      for ps in best.pairs]}


class _ProgressLine:
    """Prints one line per action pair as the executor starts it."""

    def __init__(self, result):
        self._pairs = result.best.scored.pairs
        self._step = -1

    def __call__(self, status) -> None:
        if status.step != self._step and 0 <= status.step < len(self._pairs):
            self._step = status.step
            print(f"  pair {status.step + 1}/{len(self._pairs)}: "
                  f"{self._pairs[status.step].pair.manipulate!r}", flush=True)


if __name__ == "__main__":
    raise SystemExit(main())

"""GROP demo: plan and execute a three-object dinner-table task, save the episode.

    python -m grop_drake.demo --out demo_out
    python -m grop_drake.demo --checkpoint run/model.pt --env_seed 7 --seed 3 --method petlon

Plans with GROP (or a baseline, ``--method``) on a default scene (environment ``--env_seed``,
three targets near seat positions, ``--targets`` to change them), prints the ranked task
plans with F, C and U and the executed outcome, and writes ``episode.html`` (Meshcat replay),
``episode.png`` (top-down figure) and ``summary.json`` into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

#: The FCN checkpoint shipped with the package.
DEFAULT_CHECKPOINT = Path(__file__).resolve().parent / "checkpoints" / "fcn_small.pt"
#: Default targets: three place settings, alternating near the south and north edges.
DEFAULT_TARGETS = "-1.2,-0.1;0.0,0.1;1.2,-0.05"
DEFAULT_ENV_SEED = 5


def _parse_targets(text: str) -> dict[str, np.ndarray]:
    out = {}
    for i, part in enumerate(p for p in text.split(";") if p.strip()):
        try:
            v = np.array([float(x) for x in part.split(",")])
        except ValueError:
            raise SystemExit(f"--targets: cannot parse {part!r} (want x,y;x,y;...)") from None
        if v.shape not in ((2,), (3,)):
            raise SystemExit(f"--targets: {part!r} must be x,y or x,y,z")
        out[f"t{i + 1}"] = v
    if not out:
        raise SystemExit("--targets: no target given")
    return out


def build_parser() -> argparse.ArgumentParser:
    """The demo's command line."""
    from grop_drake.planning.baselines import METHODS
    from grop_drake.scenario import add_scenario_arguments

    parser = argparse.ArgumentParser(prog="python -m grop_drake.demo", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_scenario_arguments(parser)
    parser.add_argument("--checkpoint", default=str(DEFAULT_CHECKPOINT),
                        help="FCN checkpoint (default: the shipped "
                             "grop_drake/checkpoints/fcn_small.pt)")
    parser.add_argument("--seed", type=int, default=0,
                        help="planning and execution seed (default 0)")
    parser.add_argument("--env_seed", type=int, default=DEFAULT_ENV_SEED,
                        help=f"environment (chair layout) seed (default {DEFAULT_ENV_SEED})")
    parser.add_argument("--targets", default=DEFAULT_TARGETS,
                        help=f"unloading targets 'x,y;x,y;...' (default '{DEFAULT_TARGETS}')")
    parser.add_argument("--method", default="grop", choices=sorted(METHODS),
                        help="planner (default grop)")
    parser.add_argument("--out", default="demo_out",
                        help="output folder, relative to the current directory (default: "
                             "demo_out)")
    parser.add_argument("--ground_truth_trials", type=int, default=0,
                        help="if > 0, use Monte-Carlo ground-truth heatmaps with this many "
                             "trials per cell instead of the FCN (an oracle Psi)")
    parser.add_argument("--top", type=int, default=10, help="ranked plans to print")
    parser.add_argument("--no_html", action="store_true", help="skip the Meshcat replay")
    return parser


def main(argv=None) -> int:
    """Runs the demo; returns the exit status (2 for a missing or corrupt checkpoint)."""
    args = build_parser().parse_args(argv)

    from grop_drake.image_geometry import geometry_from_scenario
    from grop_drake.learning.checkpoint import CheckpointError
    from grop_drake.planning.baselines import make_planner
    from grop_drake.planning.costs import CostModel
    from grop_drake.planning.episode import replay_episode, save_top_down_png
    from grop_drake.planning.evaluators import FcnEvaluator, GroundTruthEvaluator
    from grop_drake.planning.execution import execute_plan
    from grop_drake.planning.locations import LocationGeometry
    from grop_drake.scenario import scenario_from_args
    from grop_drake.scene import make_environment, validate_target
    from grop_drake.systems.diagrams import default_task
    from grop_drake.trial import TrialWorld

    scenario = scenario_from_args(args)
    env = make_environment(scenario, args.env_seed)
    try:
        targets = {k: validate_target(env, v) for k, v in _parse_targets(args.targets).items()}
    except ValueError as e:
        print(f"error: --targets: {e}", file=sys.stderr)
        return 2
    evaluator = None
    if args.ground_truth_trials <= 0:
        try:
            evaluator = FcnEvaluator.from_checkpoint(args.checkpoint, scenario, env)
        except (CheckpointError, ValueError) as e:
            print(f"error: cannot use the FCN checkpoint: {e}\n(train one with the learning "
                  f"package, pass --checkpoint PATH, or use --ground_truth_trials N)",
                  file=sys.stderr)
            return 2
    world = TrialWorld(scenario, env)
    if evaluator is None:
        evaluator = GroundTruthEvaluator(world, args.ground_truth_trials, seed=args.seed)
    geometry = LocationGeometry(world, targets)
    task = default_task(tuple(targets))
    planner = make_planner(args.method, evaluator, CostModel.from_scenario(scenario), args.seed)
    print(env, "| targets:", {k: np.round(v[:2], 2).tolist() for k, v in targets.items()})
    print(planner)

    result = planner.plan(task, geometry)
    print(result.table(args.top))
    print("Fea^t per (target, side):",
          ", ".join(f"{t}/{s}={f:.3f}" for (t, s), f in sorted(result.side_feasibility.items())))
    t = result.timings
    print(f"planning: {t['total']:.3f} s ({t['feasibility']:.3f} s computing heatmaps, "
          f"{t['total_excl_feasibility']:.3f} s without)")
    print("p* =", result.best)

    execution = execute_plan(world, result, args.seed)
    print(execution.table())
    print(execution)

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _, grid = geometry_from_scenario(scenario)
    png = save_top_down_png(out / "episode.png", env, execution, result, grid, world.occupancy,
                         title=f"{args.method}: {execution!r}", targets=targets)
    print("wrote", png)
    if not args.no_html:
        from pydrake.geometry import StartMeshcat

        html = replay_episode(scenario, env, execution, result, StartMeshcat(),
                             out / "episode.html", x_init=world.start)
        print("wrote", html)
    summary = {
        "method": args.method, "seed": args.seed, "env_seed": args.env_seed,
        "evaluator": repr(evaluator),
        "targets": {k: v.tolist() for k, v in targets.items()},
        "num_plans": len(result.ranked),
        "best": {"index": result.best_plan.index, "F": result.best_plan.F,
                 "C": result.best_plan.C, "U": result.best_plan.U,
                 "unloads": result.best_plan.summary()},
        "completion_rate": execution.completion_rate, "seats": execution.seats,
        "total_time_s": execution.total_time, "nav_distance_m": execution.nav_distance,
        "planning_s": dict(result.timings),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

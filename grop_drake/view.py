"""Shows a GROP scene in Meshcat and replays one trial.

    python -m grop_drake.view --seed 3 --target 0.5,-0.2 --html out/trial.html --no_wait

Without ``--goal`` the goal is the most promising cell of the target's label grid (the cell
whose ground-truth success, estimated with a few trials, is highest). ``--target`` is an
offset from the banquet table's centre (default: a random target of the environment). The
viewer keeps Meshcat running until Ctrl-C; ``--html`` also saves the replay as a
self-contained file (for headless machines), and ``--no_wait`` exits right after.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from grop_drake.cli import (
    ArgumentParser,
    UserError,
    add_quiet_argument,
    add_scenario_arguments,
    quiet_drake_logging,
    run_main,
    scenario_from_args,
    seed_int,
)
from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.station import MakeGropStation
from grop_drake.trials.trial import TrialWorld, facing_heading, run_trial
from grop_drake.visualization.replay import (
    mark_point,
    publish_timeline,
    save_static_html,
    trial_timeline,
)
from grop_drake.world.scene import make_environment, sample_targets, validate_target


def _parse_vec(text: str | None, sizes: tuple[int, ...], flag: str):
    if text is None:
        return None
    try:
        v = np.array([float(x) for x in text.split(",")])
    except ValueError:
        raise UserError(f"{flag} {text!r}: expected comma-separated numbers") from None
    if v.shape[0] not in sizes or not np.all(np.isfinite(v)):
        raise UserError(f"{flag} {text!r}: expected {' or '.join(map(str, sizes))} finite "
                        f"numbers")
    return v


def build_parser() -> ArgumentParser:
    parser = ArgumentParser("python -m grop_drake.view", __doc__)
    add_scenario_arguments(parser)
    parser.add_argument("--seed", type=seed_int, default=0, help="environment seed")
    parser.add_argument("--target", default=None,
                        help="x,y offset from the table's centre (default: random)")
    parser.add_argument("--goal", default=None, help="x,y[,theta] navigation goal (world)")
    parser.add_argument("--trial_seed", type=seed_int, default=0)
    parser.add_argument("--html", default=None, help="save the replay as static HTML here")
    parser.add_argument("--no_wait", action="store_true",
                        help="exit after publishing (default: keep Meshcat up until Ctrl-C)")
    add_quiet_argument(parser)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return run_main(lambda: _run(args), interrupted="viewer closed")


def _run(args) -> int:
    from pydrake.geometry import StartMeshcat


    quiet_drake_logging(args.verbose)
    if args.html is not None:  # checked before any work (a folder here was a traceback)
        html = Path(args.html)
        if html.is_dir():
            raise UserError(f"--html {html} is a folder; give a file name")
        if html.parent.exists() and not html.parent.is_dir():
            raise UserError(f"--html {html}: {html.parent} is not a folder")
    scenario = scenario_from_args(args)
    env = make_environment(scenario, args.seed)
    offset = _parse_vec(args.target, (2,), "--target")
    goal = _parse_vec(args.goal, (2, 3), "--goal")
    if offset is None:
        target = sample_targets(scenario, env, 1, args.seed)[0]
    else:
        try:
            target = validate_target(env, np.asarray(env.table.center) + offset)
        except ValueError as e:
            raise UserError(f"--target: {e}") from e
    world = TrialWorld(scenario, env)
    if goal is None:
        _, grid = geometry_from_scenario(scenario)
        cells = grid.cell_positions(target).reshape(-1, 2)
        best, best_rate = cells[0], -1.0
        for i, xy in enumerate(cells):
            g = np.array([xy[0], xy[1], facing_heading(xy, target)])
            rate = np.mean([run_trial(world, target, g, (args.seed, i, k)).success
                            for k in range(3)])
            if rate > best_rate:
                best, best_rate = g, rate
        goal = best
    elif goal.shape[0] == 2:
        goal = np.array([goal[0], goal[1], facing_heading(goal, target)])
    outcome = run_trial(world, target, goal, args.trial_seed, record_path=True)
    print(env, "\n", outcome)

    meshcat = StartMeshcat()
    station = MakeGropStation(scenario, env, meshcat=meshcat)
    mark_point(meshcat, "/grop/target", [target[0], target[1], env.table.top_z + 0.01])
    mark_point(meshcat, "/grop/goal", goal[:2], rgba=(1.0, 0.8, 0.0, 1.0))
    mark_point(meshcat, "/grop/landed", outcome.landed[:2],
               rgba=(0.1, 0.8, 0.1, 1.0) if outcome.success else (0.6, 0.1, 0.8, 1.0))
    timeline = trial_timeline(outcome, world.start, scenario.navigation.velocity)
    publish_timeline(station.diagram, station.plant, station.robot, timeline, meshcat)
    if args.html:
        print("wrote", save_static_html(meshcat, args.html))
    if not args.no_wait:
        print("Meshcat:", meshcat.web_url(), "(Ctrl-C to quit)", flush=True)
        while True:
            time.sleep(1.0)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

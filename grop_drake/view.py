"""Shows a GROP scene in Meshcat and replays one trial.

    python -m grop_drake.view --seed 3 --target 0.5,-0.2 --html out/trial.html

Without ``--goal`` the goal is the most promising cell of the target's label grid (the cell
whose ground-truth success, estimated with a few trials, is highest). ``--html`` saves the
replay as a self-contained file for headless machines; ``--wait`` keeps the server up.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def _parse_vec(text: str | None, n: tuple[int, ...]):
    if text is None:
        return None
    v = np.array([float(x) for x in text.split(",")])
    if v.shape[0] not in n:
        raise SystemExit(f"expected {' or '.join(map(str, n))} comma-separated numbers: {text}")
    return v


def main(argv=None) -> int:
    from pydrake.geometry import StartMeshcat

    from grop_drake.image_geometry import geometry_from_scenario
    from grop_drake.replay import mark_point, publish_timeline, save_static_html, trial_timeline
    from grop_drake.scenario import add_scenario_arguments, scenario_from_args
    from grop_drake.scene import make_environment, sample_targets
    from grop_drake.station import MakeGropStation
    from grop_drake.trial import TrialWorld, facing_heading, run_trial

    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_scenario_arguments(parser)
    parser.add_argument("--seed", type=int, default=0, help="environment seed")
    parser.add_argument("--target", default=None, help="x,y on the table (default: random)")
    parser.add_argument("--goal", default=None, help="x,y[,theta] navigation goal")
    parser.add_argument("--trial_seed", type=int, default=0)
    parser.add_argument("--html", default=None, help="save the replay as static HTML here")
    parser.add_argument("--wait", action="store_true", help="keep Meshcat running")
    args = parser.parse_args(argv)

    scenario = scenario_from_args(args)
    env = make_environment(scenario, args.seed)
    target = _parse_vec(args.target, (2, 3))
    if target is None:
        target = sample_targets(env, 1, args.seed)[0]
    world = TrialWorld(scenario, env)
    goal = _parse_vec(args.goal, (2, 3))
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
    diagram, plant, robot = MakeGropStation(scenario, env, meshcat=meshcat)
    mark_point(meshcat, "/grop/target", [target[0], target[1], env.table.top_z + 0.01])
    mark_point(meshcat, "/grop/goal", goal[:2], rgba=(1.0, 0.8, 0.0, 1.0))
    mark_point(meshcat, "/grop/landed", outcome.landed[:2],
              rgba=(0.1, 0.8, 0.1, 1.0) if outcome.success else (0.6, 0.1, 0.8, 1.0))
    timeline = trial_timeline(outcome, world.start, scenario.navigation.velocity)
    publish_timeline(diagram, plant, robot, timeline, meshcat)
    if args.html:
        print("wrote", save_static_html(meshcat, args.html))
    if args.wait:
        print("Meshcat:", meshcat.web_url(), "(Ctrl-C to quit)")
        while True:
            time.sleep(1.0)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

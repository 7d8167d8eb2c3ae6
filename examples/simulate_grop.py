"""A diagram of your own around the simulated station: GROP plans, the station executes in
closed loop, a logger of your own records, physics judges.

    python examples/simulate_grop.py [--env_seed 5] [--seed 0]

The diagram, wired the way a user's project would::

    station (GropStation: discrete plant, controllers, one camera per target)
        --color_image_<t>--> FeasibilityPredictor (Psi) --feasibility_map--> GropPlanner
        --base_pose--> GropPlanner.robot_pose                      (plan from where it stands)
    GropPlanner --plan--> PlanExecutor                             (latched at t = 0)
    station --base_pose / body_poses / robot_contacts--> PlanExecutor   (closed loop)
    PlanExecutor --base_pose_command / arm_position_command / grasp_command--> station
    station --object_poses--> PlacementLogger (this file's own LeafSystem, 2 Hz)

The executor drives each navigation path, observes where the base stopped, plans the unload
there, releases, retracts; the logger records where the objects are. The script prints every
placement physics judged and exits 1 unless the executor finished with every unload judged.
"""

from __future__ import annotations

import argparse

import numpy as np
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from grop_drake import (
    METHODS,
    CheckpointRef,
    FeasibilityPredictor,
    GropPlanner,
    LoadScenario,
    LocationGeometry,
    MakeExecutionDiagram,
    TaskDescription,
    TrialWorld,
    make_environment,
    simulate_episode,
)


class PlacementLogger(LeafSystem):
    """Logs the objects' positions (the station's ``object_poses``) twice a second."""

    def __init__(self, num_objects: int):
        super().__init__()
        self._poses = self.DeclareVectorInputPort("object_poses", 7 * num_objects)
        self.log: list[tuple[float, np.ndarray]] = []
        self.DeclarePeriodicPublishEvent(0.5, 0.0, self._record)

    def _record(self, context):
        poses = self._poses.Eval(context).reshape(-1, 7)
        self.log.append((context.get_time(), poses[:, 4:].copy()))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env_seed", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    scenario = LoadScenario()
    environment = make_environment(scenario, args.env_seed)
    table = environment.table
    offsets = {"t1": (-1.2, -0.1), "t2": (0.0, 0.1), "t3": (1.2, -0.05)}
    targets = {n: np.array([table.center[0] + dx, table.center[1] + dy, table.top_z])
               for n, (dx, dy) in offsets.items()}
    world = TrialWorld(scenario, environment, num_objects=len(targets))
    geometry = LocationGeometry(world, targets)
    task = TaskDescription.for_targets(tuple(targets))
    checkpoint = CheckpointRef.shipped(scenario)

    builder = DiagramBuilder()
    ed = MakeExecutionDiagram(scenario, environment, len(targets), world=world,
                              seed=args.seed, builder=builder, targets=targets)
    station, executor = ed.station, ed.executor
    planner = builder.AddNamedSystem("planner", GropPlanner(
        geometry, task, METHODS["grop"].planner, seed=args.seed))
    for i, (name, target) in enumerate(targets.items()):
        predictor = builder.AddNamedSystem(f"psi_{name}", FeasibilityPredictor(checkpoint))
        source = builder.AddSystem(ConstantVectorSource(target))
        builder.Connect(source.get_output_port(), predictor.GetInputPort("target"))
        builder.Connect(station.GetOutputPort(f"color_image_{name}"),
                        predictor.GetInputPort("color_image"))
        builder.Connect(predictor.GetOutputPort("feasibility_map"),
                        planner.GetInputPort(f"feasibility_map_{i}"))
    builder.Connect(station.GetOutputPort("base_pose"), planner.GetInputPort("robot_pose"))
    builder.Connect(planner.GetOutputPort("plan"), executor.GetInputPort("plan"))
    logger = builder.AddNamedSystem("logger", PlacementLogger(len(targets)))
    builder.Connect(station.GetOutputPort("object_poses"), logger.GetInputPort("object_poses"))
    diagram = builder.Build()

    episode = simulate_episode(ed, None, root=diagram)
    for p in episode.placements:
        where = "nothing released" if p.position is None else np.round(p.position, 3).tolist()
        print(f"{p.target_name}: {p.status} ({p.reason}; {where}; contacts: "
              f"{', '.join(p.contacts) or 'none'})")
    print(episode, f"| {len(logger.log)} log entries | seats {episode.seats}")
    finished = bool(episode.placements) and all(p.status != "pending"
                                                for p in episode.placements)
    return 0 if finished else 1


if __name__ == "__main__":
    raise SystemExit(main())

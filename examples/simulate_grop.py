"""A diagram of your own around the simulated station: plan with GROP, execute, log, check.

    python examples/simulate_grop.py [--env_seed 5] [--seed 0]

The diagram, wired the way a user's project would::

    station (MakeGropStation: discrete plant, controllers, one camera per target)
        --color_image_<t>--> FeasibilityPredictor (Psi) --feasibility_map--> GropPlanner
        --base_pose--> GropPlanner.robot_pose                      (plan from where it stands)
    PlanExecutor --base_pose_command / arm_position_command / grasp_command--> station
    station --object_poses--> PlacementLogger (this file's own LeafSystem, 2 Hz)

At t = 0 the planner's ``plan`` output is evaluated, executed once by the trial model for
its landing-noise draws and arm paths (``execute_plan``), turned into the executor's schedule,
and the whole episode is simulated. The logger records where the objects are; the script
prints the seats the simulation set and exits 1 if it set fewer than the kinematic model.
"""

from __future__ import annotations

import argparse

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from grop_drake import (
    METHODS,
    CheckpointRef,
    FeasibilityPredictor,
    GropPlanner,
    LoadScenario,
    LocationGeometry,
    MakeGropStation,
    TaskDescription,
    TrialWorld,
    make_environment,
)
from grop_drake.planning.execution import execute_plan
from grop_drake.systems.plan_executor import MakeExecutionSchedule, PlanExecutor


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
    world = TrialWorld(scenario, environment)
    geometry = LocationGeometry(world, targets)
    task = TaskDescription.for_targets(tuple(targets))
    checkpoint = CheckpointRef.shipped(scenario)

    station = MakeGropStation(scenario, environment, targets=targets, num_objects=len(targets))
    builder = DiagramBuilder()
    builder.AddNamedSystem("station", station.diagram)
    planner = builder.AddNamedSystem("planner", GropPlanner(
        geometry, task, METHODS["grop"].planner, seed=args.seed))
    for i, (name, target) in enumerate(targets.items()):
        predictor = builder.AddNamedSystem(f"psi_{name}", FeasibilityPredictor(checkpoint))
        source = builder.AddSystem(ConstantVectorSource(target))
        builder.Connect(source.get_output_port(), predictor.GetInputPort("target"))
        builder.Connect(station.diagram.GetOutputPort(f"color_image_{name}"),
                        predictor.GetInputPort("color_image"))
        builder.Connect(predictor.GetOutputPort("feasibility_map"),
                        planner.GetInputPort(f"feasibility_map_{i}"))
    builder.Connect(station.diagram.GetOutputPort("base_pose"),
                    planner.GetInputPort("robot_pose"))
    executor = builder.AddNamedSystem("executor", PlanExecutor(len(targets), station.start))
    for port in ("base_pose_command", "arm_position_command", "grasp_command"):
        builder.Connect(executor.GetOutputPort(port), station.diagram.GetInputPort(port))
    logger = builder.AddNamedSystem("logger", PlacementLogger(len(targets)))
    builder.Connect(station.diagram.GetOutputPort("object_poses"),
                    logger.GetInputPort("object_poses"))
    diagram = builder.Build()

    context = diagram.CreateDefaultContext()
    result = planner.GetOutputPort("plan").Eval(planner.GetMyContextFromRoot(context))
    print(result.table(3))
    execution = execute_plan(world, result, args.seed)
    schedule = MakeExecutionSchedule(execution, scenario, len(targets),
                                     occupancy=world.occupancy)
    executor.set_schedule(executor.GetMyMutableContextFromRoot(context), schedule)
    Simulator(diagram, context).AdvanceTo(schedule.duration)

    final = logger.log[-1][1]
    tolerance = scenario.manipulation.unload_tolerance
    seats = {}
    for u in schedule.unloads:
        p = final[u.object_index] if u.object_index is not None else None
        ok = p is not None and abs(p[2] - table.top_z) < 0.02 and \
            float(np.linalg.norm(p[:2] - u.target[:2])) <= tolerance
        seats[u.target_name] = bool(ok)
        where = "not released" if p is None else np.round(p, 3).tolist()
        print(f"{u.target_name}: object at {where} -> {'set' if ok else 'not set'}")
    print(f"simulated {schedule.duration:.1f} s; {len(logger.log)} log entries; seats {seats}; "
          f"kinematic model: {execution.seats}")
    return 0 if sum(seats.values()) >= sum(execution.seats.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())

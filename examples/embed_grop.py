"""Build your own Drake diagram with grop_drake's camera, FeasibilityPredictor and GropPlanner.

    python examples/embed_grop.py [--scenario_name banquet_shifted] [--method grop_sharp]

Nothing here uses grop_drake's own diagram builders: the example wires the pieces the way a
user's project would, in a ``DiagramBuilder`` of its own::

    SceneGraph --query--> RgbdSensor (one top-down camera per target)
        --color_image--> FeasibilityPredictor (Psi, the shipped checkpoint)
        --feasibility_map--> GropPlanner (Algorithm 1) --plan / base_goals--> (exported)

then evaluates the planner's output port and prints p*. It works from an installed wheel
(the models, scenarios and checkpoint come from the package) and from a source checkout.
"""

from __future__ import annotations

import argparse

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from grop_drake import (
    METHODS,
    AddTopDownCamera,
    AddWorld,
    CheckpointRef,
    FeasibilityPredictor,
    GropPlanner,
    LoadScenario,
    LocationGeometry,
    TaskDescription,
    TrialWorld,
    X_WCamera,
    make_environment,
)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario_name", default="banquet")
    parser.add_argument("--method", default="grop", choices=["grop", "grop_sharp",
                                                             "fcn_planning", "dvh"])
    parser.add_argument("--env_seed", type=int, default=5)
    args = parser.parse_args(argv)

    scenario = LoadScenario(scenario_name=args.scenario_name)
    environment = make_environment(scenario, args.env_seed)
    table = environment.table
    # Three place settings, relative to wherever the scenario put the table.
    offsets = {"t1": (-1.2, -0.3), "t2": (0.0, 0.3), "t3": (1.2, -0.3)}
    targets = {n: np.array([table.center[0] + dx, table.center[1] + dy, table.top_z])
               for n, (dx, dy) in offsets.items()}

    # The planner needs the world's geometry (occupancy, collision checks) for its locations.
    geometry = LocationGeometry(TrialWorld(scenario, environment), targets)
    task = TaskDescription.for_targets(tuple(targets))
    checkpoint = CheckpointRef.shipped(scenario)

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    AddWorld(plant, scenario, environment)
    plant.Finalize()
    planner = builder.AddSystem(GropPlanner(geometry, task, METHODS[args.method].planner))
    for i, (name, target) in enumerate(targets.items()):
        camera = AddTopDownCamera(builder, scene_graph, scenario.camera, name=f"camera_{name}")
        camera.set_default_X_PB(X_WCamera(target, scenario.camera))
        predictor = builder.AddSystem(FeasibilityPredictor(checkpoint))
        source = builder.AddSystem(ConstantVectorSource(target))
        builder.Connect(source.get_output_port(), predictor.GetInputPort("target"))
        builder.Connect(camera.color_image_output_port(), predictor.GetInputPort("color_image"))
        builder.Connect(predictor.GetOutputPort("feasibility_map"),
                        planner.GetInputPort(f"feasibility_map_{i}"))
    builder.ExportInput(planner.GetInputPort("robot_pose"), "robot_pose")
    builder.ExportOutput(planner.GetOutputPort("plan"), "plan")
    builder.ExportOutput(planner.GetOutputPort("base_goals"), "base_goals")
    diagram = builder.Build()

    context = diagram.CreateDefaultContext()
    diagram.GetInputPort("robot_pose").FixValue(context, geometry.x_init)
    result = diagram.GetOutputPort("plan").Eval(context)
    goals = diagram.GetOutputPort("base_goals").Eval(context).reshape(-1, 3)
    print(f"{environment} on table {table}")
    print(result.table(5))
    for name, goal in zip(targets, goals, strict=True):
        print(f"{name}: base goal {np.round(goal, 3).tolist()}")
    assert result.is_feasible and np.all(np.isfinite(goals))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

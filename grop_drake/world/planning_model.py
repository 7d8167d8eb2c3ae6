"""The planning model of the world: a RobotDiagram (plant + SceneGraph, no camera, no
controllers) of the static world, the environment and the robot, and its collision checker.

Every kinematic check of the project (a trial's goal, landing and arm motions, the occupancy
map, the closed-loop executor's unload planning) is asked of this model; the simulated station
(:mod:`grop_drake.station`) is built from the same scenario and models.

A model may carry ``num_objects`` copies of the carried object as movable obstacles of the arm
(parked out of the world until :meth:`PlanningModel.X_WParked` is replaced by a placement):
the executor's view of the world as it is, objects already placed included.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.common import Parallelism
from pydrake.math import RigidTransform
from pydrake.planning import RobotDiagramBuilder, SceneGraphCollisionChecker

from grop_drake.resources import MakeParser
from grop_drake.world.objects import AddCarriedObjects
from grop_drake.world.robot import AddMobileManipulator, RobotModels
from grop_drake.world.scenario import Scenario
from grop_drake.world.scene import Environment
from grop_drake.world.tables import AddWorld

__all__ = ["MakeCollisionChecker", "MakePlanningDiagram", "PlanningModel"]


@dataclass
class PlanningModel:
    """The planning RobotDiagram and the handles the planners need.

    Attributes:
        diagram: The RobotDiagram.
        robot: The robot's model instances.
        objects: The object obstacles' free bodies (empty unless ``num_objects`` > 0).
    """

    diagram: object
    robot: RobotModels
    objects: tuple = ()

    @property
    def plant(self):
        return self.diagram.plant()

    @property
    def robot_instances(self):
        return [self.robot.base, self.robot.arm, self.robot.gripper]

    @staticmethod
    def X_WParked(k: int) -> RigidTransform:
        """Where object obstacle ``k`` waits until it is placed: far below the floor, outside
        every check and the occupancy map's height band."""
        return RigidTransform([0.0, 0.0, -10.0 - 0.5 * k])


def MakePlanningDiagram(scenario: Scenario, environment: Environment | None, *,
                        num_objects: int = 0) -> PlanningModel:
    """A RobotDiagram (plant + SceneGraph, no camera) of the world and the mobile manipulator,
    with ``num_objects`` parked object obstacles (``scenario.simulation.object``) that collide
    with the robot only."""
    builder = RobotDiagramBuilder(time_step=0.0)
    plant = builder.plant()
    parser = MakeParser(plant, package_xmls=scenario.package_xmls)
    AddWorld(plant, scenario, environment, parser)
    robot = AddMobileManipulator(plant, parser)
    objects = AddCarriedObjects(plant, parser, scenario.simulation.object, robot, num_objects,
                                obstacles_only_for_robot=True)
    plant.Finalize()
    for k, body in enumerate(objects):
        plant.SetDefaultFloatingBaseBodyPose(body, PlanningModel.X_WParked(k))
    diagram = builder.Build()
    return PlanningModel(diagram, robot, tuple(objects))


def MakeCollisionChecker(model: PlanningModel, edge_step_size: float = 0.05):
    """A SceneGraphCollisionChecker over the whole robot (base planar joint + arm)."""
    return SceneGraphCollisionChecker(
        model=model.diagram,
        robot_model_instances=model.robot_instances,
        edge_step_size=edge_step_size,
        env_collision_padding=0.0,
        self_collision_padding=0.0,
        # One context: our workers are processes; more only logs and allocates.
        implicit_context_parallelism=Parallelism(1),
    )

"""The Drake station: the simulation diagram of the world and the robot, with its controllers.

* :mod:`~.control`: the discrete plant's controllers and carried objects (base PD, arm PD with
  gravity feed-forward, the grasp), the robot's default state;
* :mod:`~.diagram`: :func:`MakeGropStation` (the simulation diagram and its ports), the
  planning diagram and the collision checker.
"""

from grop_drake.world.station.control import (
    ARM_PD_GAINS,
    BASE_PD_GAINS,
    GRASP_DEPTH,
    GRASP_GAINS,
    OBJECT_URIS,
    AddCarriedObjects,
    ArmGravityCompensation,
    BasePdController,
    GraspController,
    X_BaseRack,
    X_GripperObject,
    X_WLoadedObject,
    set_default_robot_positions,
    wrap_angle,
)
from grop_drake.world.station.diagram import (
    STATION_INPUT_PORTS,
    STATION_OUTPUT_PORTS,
    GropStation,
    MakeCollisionChecker,
    MakeGropStation,
    MakePlanningDiagram,
    PlanningModel,
)

__all__ = ["ARM_PD_GAINS", "AddCarriedObjects", "ArmGravityCompensation", "BASE_PD_GAINS",
           "BasePdController", "GRASP_DEPTH", "GRASP_GAINS", "GraspController", "GropStation",
           "MakeCollisionChecker", "MakeGropStation", "MakePlanningDiagram", "OBJECT_URIS",
           "PlanningModel", "STATION_INPUT_PORTS", "STATION_OUTPUT_PORTS", "X_BaseRack",
           "X_GripperObject", "X_WLoadedObject", "set_default_robot_positions", "wrap_angle"]
__all__ += ["control", "diagram"]

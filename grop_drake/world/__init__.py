"""The world model: the typed scenario, the hall and its tables, the robot, the environment
generator, the top-down camera, the planning model and the navigation map (the simulated
station is :mod:`grop_drake.station`).

Floors inside the package (each imports only from those above it in this list):

* :mod:`~grop_drake.world.scenario`: the typed :class:`Scenario`, the single source of truth;
* :mod:`~grop_drake.world.ur5e_dh`: the UR5e's DH table (the model and the closed-form IK
  both read it);
* :mod:`~grop_drake.world.scenario_io`: loading, dumping, fingerprinting and overriding it
  (:func:`LoadScenario`, :func:`with_overrides`);
* :mod:`~grop_drake.world.tables`: the scenario's directives into a plant, the tables read
  back from the plant (:class:`TableGeometry`);
* :mod:`~grop_drake.world.robot`: the UR5e on the RMP 110 base (:func:`AddMobileManipulator`);
* :mod:`~grop_drake.world.scene`: chairs, people and targets relative to the actual tables;
* :mod:`~grop_drake.world.camera`: the top-down camera (``CameraConfig``) and its renderer;
* :mod:`~grop_drake.world.objects`: the carried objects' models and grasp pose;
* :mod:`~grop_drake.world.navigation`: the occupancy map, shortest paths and travel time;
* :mod:`~grop_drake.world.planning_model`: the planning RobotDiagram and its collision
  checker (:func:`MakePlanningDiagram`, :func:`MakeCollisionChecker`).
"""

from grop_drake.world.camera import (
    AddTopDownCamera,
    MakeTopDownCameraConfig,
    TopDownRenderer,
    X_WCamera,
)
from grop_drake.world.navigation import GridSpec, NavigationError, Navigator, OccupancyMap, Path2D
from grop_drake.world.planning_model import (
    MakeCollisionChecker,
    MakePlanningDiagram,
    PlanningModel,
)
from grop_drake.world.robot import MAX_REACH, Q_CARRY, AddMobileManipulator, RobotModels
from grop_drake.world.scenario import DEFAULT_SCENARIO_NAME, NoiseModel, Scenario, ScenarioError
from grop_drake.world.scenario_io import (
    WORLD_PARAMETERS,
    LoadScenario,
    dump_scenario,
    outcome_world,
    parameter_overrides,
    scenario_fingerprint,
    scenario_from_yaml,
    scenario_names,
    scenario_values,
    shipped_fingerprint,
    with_overrides,
)
from grop_drake.world.scene import Environment, make_environment, sample_targets
from grop_drake.world.tables import AddWorld, TableGeometry, table_geometry

__all__ = ["DEFAULT_SCENARIO_NAME", "MAX_REACH", "Q_CARRY", "AddMobileManipulator",
           "AddTopDownCamera", "AddWorld", "Environment", "GridSpec",
           "LoadScenario", "MakeCollisionChecker", "MakePlanningDiagram", "PlanningModel",
           "MakeTopDownCameraConfig", "NavigationError", "Navigator", "NoiseModel",
           "OccupancyMap", "Path2D", "RobotModels", "Scenario", "ScenarioError",
           "TableGeometry", "TopDownRenderer", "X_WCamera", "dump_scenario", "make_environment",
           "sample_targets", "scenario_from_yaml", "scenario_names", "table_geometry",
           "with_overrides"]
#: The rest of what ``grop_drake.world.scenario`` exported before its loading half moved to
#: :mod:`~grop_drake.world.scenario_io` (so ``from grop_drake.world import ...`` finds it).
__all__ += ["WORLD_PARAMETERS", "outcome_world", "parameter_overrides", "scenario_fingerprint",
            "scenario_values", "shipped_fingerprint"]
#: The submodules are public too (pdoc documents the submodules that ``__all__`` names).
__all__ += ["camera", "navigation", "objects", "planning_model", "robot", "scenario",
            "scenario_io", "scene", "tables", "ur5e_dh"]

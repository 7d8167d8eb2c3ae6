"""The simulated station: the world in which plans are executed and physics judges them.

* :mod:`~.control`: the controllers (Drake's ``PidController`` on the base, the plant's
  implicit PD on the gravity-free arm) and the wrapped ``base_pose``;
* :mod:`~.holds`: physical holds (SAP weld constraints, switched between steps, closing only
  within :data:`~.holds.HOLD_DISTANCE`), the carry rack;
* :mod:`~.diagram`: :class:`GropStation` (a Diagram; :func:`MakeGropStation`);
* :mod:`~.drive`: the differential-drive base motion and its swept check;
* :mod:`~.program`: a plan as executor steps;
* :mod:`~.executor`: :class:`PlanExecutor`, the closed-loop executor (plan and observed robot
  in, station commands and placements out);
* :mod:`~.judge`: how physics judges a placement;
* :mod:`~.episode`: :func:`MakeExecutionDiagram` and :func:`simulate_episode`;
* :mod:`~.physics`: one trial under physics (:func:`run_physics_trial`, ``full`` and
  ``unload_only``), and :class:`PhysicsJudge`, physics as the judge every scoring path
  takes (:func:`make_judge`);
* :mod:`~.check`: the kinematic trial model checked against physics (the bench procedure).
"""

from grop_drake.station.control import (
    ARM_PD_GAINS,
    BASE_PD_GAINS,
    BasePoseOutput,
    set_default_robot_positions,
    unwrap_toward,
    wrap_angle,
)
from grop_drake.station.diagram import (
    STATION_INPUT_PORTS,
    STATION_OUTPUT_PORTS,
    GropStation,
    MakeGropStation,
    RobotContactMonitor,
)
from grop_drake.station.drive import (
    ACCELERATION,
    ANGULAR_ACCELERATION,
    TURN_RATE,
    BaseDrive,
    drive_to,
    plan_drive,
)
from grop_drake.station.episode import (
    EpisodeResult,
    ExecutionDiagram,
    MakeExecutionDiagram,
    simulate_episode,
)
from grop_drake.station.executor import EXECUTOR_PERIOD, ExecutorStatus, PlanExecutor
from grop_drake.station.holds import (
    HOLD_DISTANCE,
    IN_GRIPPER,
    IN_RACK,
    PARKED,
    RELEASED,
    HoldError,
    Holds,
    X_BaseRack,
    X_WLoadedObject,
)
from grop_drake.station.judge import MAX_TILT, ON_TABLE_TOLERANCE, Placement, judge_pose
from grop_drake.station.physics import (
    PHYSICS_MODES,
    PhysicsJudge,
    PhysicsOutcome,
    PhysicsTrialWorld,
    make_judge,
    run_physics_trial,
)
from grop_drake.station.program import ExecutionProgram, ProgramStep

__all__ = ["ACCELERATION", "ANGULAR_ACCELERATION", "ARM_PD_GAINS", "BASE_PD_GAINS", "BaseDrive",
           "BasePoseOutput", "EXECUTOR_PERIOD",
           "EpisodeResult", "ExecutionDiagram", "ExecutionProgram", "ExecutorStatus",
           "GropStation", "HOLD_DISTANCE", "HoldError", "Holds", "IN_GRIPPER", "IN_RACK",
           "MAX_TILT", "MakeExecutionDiagram", "MakeGropStation", "ON_TABLE_TOLERANCE",
           "PARKED", "PHYSICS_MODES", "PhysicsJudge", "PhysicsOutcome", "PhysicsTrialWorld",
           "Placement",
           "plan_drive",
           "PlanExecutor", "ProgramStep", "RELEASED", "RobotContactMonitor",
           "STATION_INPUT_PORTS", "STATION_OUTPUT_PORTS", "simulate_episode", "TURN_RATE",
           "X_BaseRack", "X_WLoadedObject", "drive_to", "judge_pose", "make_judge",
           "run_physics_trial",
           "set_default_robot_positions", "unwrap_toward", "wrap_angle"]
__all__ += ["check", "control", "diagram", "drive", "episode", "executor", "holds", "judge",
            "physics", "program"]

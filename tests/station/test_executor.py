"""The closed-loop executor's parts: drive, program, judge, and the executor's update."""

import math

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator

from grop_drake.station import (
    ACCELERATION,
    ANGULAR_ACCELERATION,
    IN_GRIPPER,
    MAX_TILT,
    ON_TABLE_TOLERANCE,
    TURN_RATE,
    ExecutionProgram,
    MakeExecutionDiagram,
    judge_pose,
    plan_drive,
)
from grop_drake.trials.trial import TrialWorld, facing_heading, noisy_landing, trial_rng
from grop_drake.world.robot import Q_CARRY
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import make_environment


@pytest.fixture(scope="module")
def world():
    s = LoadScenario()
    env = make_environment(s, 3)
    return TrialWorld(s, env, num_objects=1)


def _passes_through(drive, corners) -> bool:
    """The drive's knots hold ``corners`` in order, first and last included."""
    index = [int(np.flatnonzero(np.all(np.isclose(drive.poses, c, atol=1e-12), axis=1))[0])
             for c in corners]
    return index[0] == 0 and index[-1] == len(drive.poses) - 1 and index == sorted(set(index))


def test_drive_is_turn_then_straight_at_the_scenario_speed():
    drive = plan_drive([0.0, 0.0, 0.0], None, [1.0, 1.0, math.pi], 0.5)
    # Turn to 45 deg, drive sqrt 2 m, turn to pi: headings continuous.
    assert _passes_through(drive, [[0, 0, 0], [0, 0, math.pi / 4], [1, 1, math.pi / 4],
                                   [1, 1, math.pi]])
    # Each move: its length at the cruise speed plus one ramp (speed / acceleration).
    assert drive.duration == pytest.approx(
        math.pi / 4 / TURN_RATE + TURN_RATE / ANGULAR_ACCELERATION
        + math.sqrt(2) / 0.5 + 0.5 / ACCELERATION
        + 0.75 * math.pi / TURN_RATE + TURN_RATE / ANGULAR_ACCELERATION)
    # The speed never exceeds the cruise speed and changes by at most the acceleration.
    dt = np.diff(drive.times)
    v = np.linalg.norm(np.diff(drive.poses[:, :2], axis=0), axis=1) / dt
    w = np.abs(np.diff(drive.poses[:, 2])) / dt
    assert v.max() == pytest.approx(0.5) and w.max() == pytest.approx(TURN_RATE)
    mid = 0.5 * (drive.times[1:] + drive.times[:-1])
    for rate, limit in ((v, ACCELERATION), (w, ANGULAR_ACCELERATION)):
        jumps = np.abs(np.diff(np.r_[0.0, rate, 0.0])) / np.diff(np.r_[0.0, mid,
                                                                         drive.times[-1]])
        assert jumps.max() <= limit * (1 + 1e-9)
    # A move too short to reach the speed: a triangle, still from rest to rest.
    short = plan_drive([0.0, 0.0, 0.0], None, [0.1, 0.0, 0.0], 0.5)
    assert short.duration == pytest.approx(2 * math.sqrt(0.1 / ACCELERATION))
    np.testing.assert_allclose(short.end, [0.1, 0, 0])
    # Behind the robot: it reverses instead of turning round.
    back = plan_drive([0.0, 0.0, 0.0], None, [-1.0, 0.0, 0.0], 0.5)
    np.testing.assert_allclose(back.poses[:, 2], 0.0)
    np.testing.assert_allclose(back.end, [-1, 0, 0])
    # A heading past pi is continued, not wrapped: the servo never spins a whole turn.
    cont = plan_drive([0.0, 0.0, 3.0], None, [0.0, 0.0, -3.0], 0.5)
    assert cont.end[2] == pytest.approx(2 * math.pi - 3.0)


def test_swept_check_finds_the_table_on_the_way(world):
    table = world.environment.table
    y = table.center[1] - table.size[1] / 2 - 1.8  # beyond the chairs
    clear = plan_drive([table.center[0] - 1.0, y, 0.0], None, [table.center[0] + 1.0, y, 0.0],
                      0.5)
    assert clear.swept_free(world)
    # Through the table's middle: not free, though both ends are.
    across = plan_drive([table.center[0], y, math.pi / 2], None,
                       [table.center[0], table.center[1] + table.size[1] / 2 + 1.8,
                        math.pi / 2], 0.5)
    assert world.base_free(across.poses[0]) and world.base_free(across.end)
    assert not across.swept_free(world)


def test_judge_pose():
    class Table:
        top_z = 0.75

        @staticmethod
        def contains_xy(p):
            return abs(p[0]) < 1 and abs(p[1]) < 0.5

    y = np.array([0.2, 0.1, 0.75])
    tol = 0.1
    assert judge_pose(RigidTransform([0.25, 0.1, 0.75]), y, Table, tol)[0] == "placed"
    assert judge_pose(RigidTransform([0.35, 0.1, 0.75]), y, Table, tol)[0] == "off_target"
    tilted = RigidTransform(RotationMatrix.MakeXRotation(MAX_TILT + 0.05), [0.2, 0.1, 0.75])
    assert judge_pose(tilted, y, Table, tol)[0] == "tipped"
    floor = RigidTransform([0.2, 0.1, 0.75 - 2 * ON_TABLE_TOLERANCE])
    assert judge_pose(floor, y, Table, tol)[0] == "dropped"
    status, error, tilt = judge_pose(RigidTransform([0.2, 0.1 + 0.09, 0.75]), y, Table, tol)
    assert status == "placed" and error == pytest.approx(0.09) and tilt == 0.0


def test_executor_plans_the_unload_where_the_base_is_observed(world):
    s, env = world.scenario, world.environment
    ed = MakeExecutionDiagram(s, env, 1, world=world)
    ex = ed.executor
    table = env.table
    target = np.array([table.center[0], table.center[1] - table.size[1] / 2 + 0.25, 0.75])
    xy = target[:2] - (0.0, 0.7)
    goal = np.array([xy[0], xy[1], facing_heading(xy, target)])
    context = ex.CreateDefaultContext()
    ex.GetInputPort("body_poses").FixValue(context, AbstractValue.Make(
        [RigidTransform()] * ed.station.plant.num_bodies()))
    ex.GetInputPort("robot_contacts").FixValue(context, AbstractValue.Make(()))
    ex.GetInputPort("base_pose").FixValue(context, goal)
    # Idle (no plan): hold the base where it is observed at initialization (not the start).
    Simulator(ex, context).Initialize()
    np.testing.assert_allclose(ex.GetOutputPort("base_pose_command").Eval(context), goal)
    assert not np.allclose(goal, ed.station.start)
    program = ExecutionProgram.single_unload(target, goal, (4, 2), drive=False)
    ex.GetInputPort("plan").FixValue(context, AbstractValue.Make(program))
    Simulator(ex, context).AdvanceTo(0.01)  # the update at t = 0: start, plan the unload
    run = ex.run(context)
    assert run.phase == "unload_arm" and run.grasp == (IN_GRIPPER,)
    np.testing.assert_allclose(run.placements[0].landed, goal)
    # The arm path starts at the carry pose and ends at the place configuration.
    np.testing.assert_allclose(run.arm_q[0], Q_CARRY, atol=1e-9)
    context.SetTime(run.arm_t[-1])
    np.testing.assert_allclose(ex.GetOutputPort("arm_position_command").Eval(context),
                               run.arm_q[-1])
    # Observed 2 m away from the table, the same unload cannot be planned: not attempted.
    far = ex.CreateDefaultContext()
    for name in ("body_poses", "robot_contacts", "plan"):
        ex.GetInputPort(name).FixValue(far, ex.GetInputPort(name).Eval(context)
                                       if name != "plan" else AbstractValue.Make(program))
    ex.GetInputPort("base_pose").FixValue(far, goal - (0.0, 2.0, 0.0))
    Simulator(ex, far).AdvanceTo(0.01)
    (p,) = ex.run(far).placements
    assert p.status == "not_attempted" and p.reason == "unreachable"


def test_landing_is_the_kinematic_trials_draw(world):
    s = world.scenario
    goal = np.array([0.5, -1.5, 1.0])
    step = ExecutionProgram.single_unload([0, 0, 0.75], goal, (3, 1)).steps[0]
    assert step.seed == (3, 1) and step.noisy
    expected = noisy_landing(goal, s, trial_rng((3, 1)))
    assert not np.allclose(expected, goal)  # the scenario's noise is on
    np.testing.assert_array_equal(noisy_landing(step.goal, s, trial_rng(step.seed)), expected)

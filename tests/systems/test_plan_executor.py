"""ExecutionSchedule / PlanExecutor: a plan's goals, noise draws and arm paths as commands."""

import math

import numpy as np
import pytest

from grop_drake.planning.execution import ExecutedAction, ExecutionResult
from grop_drake.systems.plan_executor import (
    IN_GRIPPER,
    IN_RACK,
    TURN_RATE,
    ExecutionSchedule,
    MakeExecutionSchedule,
    PlanExecutor,
)
from grop_drake.task_planning.symbols import ActionPair, Load, Location, Navigate
from grop_drake.world.robot import Q_CARRY
from grop_drake.world.scenario_io import LoadScenario

START = np.array([-1.2, -2.4, -math.pi / 2])
GOAL = np.array([0.0, -1.0, math.pi / 2])
LANDED = GOAL + [0.03, -0.02, 0.05]
Q_PLACE = Q_CARRY + 0.4


def _actions():
    """A load, then one successful and one failed unload (hand-made, as execute_plan
    reports them)."""
    loading = Location("loading", side="south")
    load = ExecutedAction(index=0, pair=ActionPair(Navigate(loading, loading), Load("o1", loading)),
                          target_name=None, target=None,
                          predicted_feasibility=1.0, goal_feasibility=1.0, predicted_cost=1.7,
                          goal=START, start=START, landed=START, end_pose=START, success=True,
                          reason="assumed", nav_distance=0.0, arm_duration=1.7)
    path = np.array([START[:2], [-0.5, -1.5], GOAL[:2]])
    unload = ExecutedAction(index=1, pair=None, target_name="t1", target=np.array([0, 0, .75]),
                            predicted_feasibility=0.8, goal_feasibility=0.8,
                            predicted_cost=5.0, goal=GOAL, start=START, landed=LANDED,
                            end_pose=LANDED, success=True, reason="ok", nav_distance=2.3,
                            arm_duration=2.0, base_path=path, arm_times=np.array([0, 1.0, 2.0]),
                            arm_waypoints=np.array([Q_CARRY, Q_CARRY + 0.2, Q_PLACE]),
                            placed=np.array([0.0, 0.0, 0.85]))
    failed = ExecutedAction(index=2, pair=None, target_name="t2", target=np.array([1, 0, .75]),
                            predicted_feasibility=0.5, goal_feasibility=0.5,
                            predicted_cost=5.0, goal=GOAL + [1, 0, 0], start=LANDED,
                            landed=GOAL + [1, 0, 0], end_pose=GOAL + [1, 0, 0], success=False,
                            reason="unreachable", nav_distance=1.0, arm_duration=0.0,
                            base_path=np.array([LANDED[:2], GOAL[:2] + [1, 0]]))
    return (load, unload, failed)


@pytest.fixture(scope="module")
def schedule():
    scenario = LoadScenario()
    return scenario, MakeExecutionSchedule(ExecutionResult("t", _actions(), 0.6), scenario, 2)


def test_schedule_drives_to_the_noisy_landing_and_plays_the_arm_path(schedule):
    scenario, s = schedule
    (u1, u2) = s.unloads
    assert u1.object_index == 0 and u1.release_time is not None and u1.kinematic_success
    assert u2.object_index is None and u2.release_time is None and not u2.kinematic_success
    settle = scenario.simulation.settle_time
    t_release = u1.release_time
    # At the release the base is at the landing pose x' (not the goal), the arm at the place
    # configuration, and the object leaves the gripper.
    base = s.base.value(t_release).ravel()
    np.testing.assert_allclose(base[:2], LANDED[:2], atol=1e-9)
    assert math.remainder(base[2] - LANDED[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(s.arm.value(t_release - settle).ravel(), Q_PLACE, atol=1e-9)
    np.testing.assert_allclose(s.arm.value(t_release - settle - 1.0).ravel(), Q_CARRY + 0.2,
                               atol=1e-9)
    assert s.grasp(t_release - 1e-3)[0] == IN_GRIPPER and s.grasp(t_release + 1e-3)[0] == 0
    # Loaded into the rack during the load, into the gripper when the base sets off.
    assert s.grasp(1.0)[0] == IN_RACK
    # The arm returns to the carry pose; the failed unload only drives (the arm stays).
    np.testing.assert_allclose(s.arm.value(s.duration).ravel(), Q_CARRY, atol=1e-9)
    np.testing.assert_allclose(s.base.value(s.duration).ravel()[:2], GOAL[:2] + [1, 0],
                               atol=1e-9)


def test_drive_is_turn_then_straight_at_the_scenario_speed(schedule):
    scenario, s = schedule
    v = scenario.navigation.velocity
    # Before the arm moves, the drive took the path length / v plus the turns / TURN_RATE.
    legs = np.linalg.norm(np.diff(np.array([START[:2], [-0.5, -1.5], LANDED[:2]]), axis=0),
                          axis=1)
    t_release = s.unloads[0].release_time
    settle = scenario.simulation.settle_time
    drive = t_release - settle - 2.0 - settle - 1.7
    assert drive >= legs.sum() / v - 1e-9
    assert drive <= legs.sum() / v + 3 * math.pi / TURN_RATE
    # Mid-leg the heading is constant (straight, no crabbing).
    knots = s.base.get_segment_times()
    headings = [s.base.value(t).ravel()[2] for t in knots]
    assert len(set(np.round(headings, 9))) < len(headings)


def test_executor_outputs_the_schedule():
    scenario, s = LoadScenario(), None
    s = MakeExecutionSchedule(ExecutionResult("t", _actions(), 0.6), scenario, 2)
    system = PlanExecutor(2, START)
    context = system.CreateDefaultContext()
    # Default: hold the start, arm in carry, nothing held.
    np.testing.assert_allclose(system.GetOutputPort("base_pose_command").Eval(context), START)
    np.testing.assert_allclose(system.GetOutputPort("arm_position_command").Eval(context),
                               Q_CARRY)
    system.set_schedule(context, s)
    t = s.unloads[0].release_time - 1e-3
    context.SetTime(t)
    np.testing.assert_allclose(system.GetOutputPort("base_pose_command").Eval(context),
                               s.base.value(t).ravel())
    np.testing.assert_allclose(system.GetOutputPort("arm_position_command").Eval(context),
                               s.arm.value(t).ravel())
    np.testing.assert_allclose(system.GetOutputPort("grasp_command").Eval(context), s.grasp(t))
    with pytest.raises(ValueError, match="objects"):
        system.set_schedule(context, ExecutionSchedule.hold(START, 3))


def test_more_unloads_than_objects_is_an_error():
    with pytest.raises(ValueError, match="no object"):
        MakeExecutionSchedule(ExecutionResult("t", _actions(), 0.6), LoadScenario(), 0)

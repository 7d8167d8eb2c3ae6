"""GropStation: a Diagram with Drake's controllers, weld holds, no camera unless asked."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.sensors import RgbdSensor

from grop_drake.station import (
    BASE_PD_GAINS,
    HOLD_DISTANCE,
    IN_GRIPPER,
    IN_RACK,
    PARKED,
    RELEASED,
    STATION_INPUT_PORTS,
    STATION_OUTPUT_PORTS,
    BasePoseOutput,
    GropStation,
    HoldError,
    MakeGropStation,
    X_BaseRack,
)
from grop_drake.world.robot import Q_CARRY
from grop_drake.world.scenario import ScenarioError
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import make_environment
from grop_drake.world.tables import table_geometry


@pytest.fixture(scope="module")
def station():
    s = LoadScenario()
    return s, MakeGropStation(s, make_environment(s, 3), num_objects=2)


def _context(st, holds=(RELEASED, RELEASED), base=None, q=Q_CARRY):
    context = st.CreateDefaultContext()
    st.GetInputPort("base_pose_command").FixValue(context, st.start if base is None else base)
    st.GetInputPort("arm_position_command").FixValue(context, q)
    st.GetInputPort("grasp_command").FixValue(context, np.asarray(holds, dtype=float))
    st.set_holds(context, holds)
    return context


def test_a_diagram_with_named_ports_and_the_default_state(station):
    s, st = station
    assert isinstance(st, Diagram) and st.diagram is st
    builder = DiagramBuilder()
    builder.AddSystem(MakeGropStation(s))  # a System a user adds as it is
    builder.Build()
    for name in STATION_INPUT_PORTS:
        assert st.HasInputPort(name)
    for name in STATION_OUTPUT_PORTS:
        assert st.HasOutputPort(name)
    assert st.plant.time_step() == s.simulation.time_step > 0
    context = st.CreateDefaultContext()
    np.testing.assert_allclose(st.GetOutputPort("base_pose").Eval(context), s.robot_start)
    np.testing.assert_allclose(st.GetOutputPort("arm_position").Eval(context), Q_CARRY)
    poses = st.GetOutputPort("object_poses").Eval(context).reshape(-1, 7)
    assert poses.shape == (2, 7) and poses[:, 6] == pytest.approx(0.75, abs=0.01)
    # Drake activates every constraint in a new context: the station says so.
    assert list(st.active_holds(context)) == [IN_GRIPPER, IN_GRIPPER]


def test_no_camera_unless_asked(station):
    s, st = station
    assert not [x for x in st.GetSystems() if isinstance(x, RgbdSensor)]
    assert not st.HasOutputPort("color_image")
    with_camera = MakeGropStation(s, camera=True, targets={"t": np.array([0.0, 0.0, 0.75])})
    sensors = [x for x in with_camera.GetSystems() if isinstance(x, RgbdSensor)]
    assert len(sensors) == 2 and with_camera.HasOutputPort("color_image_t")
    image = with_camera.GetOutputPort("color_image").Eval(with_camera.CreateDefaultContext())
    assert image.data.shape == (s.camera.height, s.camera.width, 4)


def test_a_start_inside_the_table_is_refused_by_the_station():
    """Before: only the commands checked the world; MakeGropStation built a robot inside the
    banquet table."""
    s = LoadScenario()
    center = table_geometry(s).center
    inside = dataclasses.replace(s, robot_start=(float(center[0]), float(center[1]), 0.0))
    with pytest.raises(ScenarioError, match="start"):
        MakeGropStation(inside)


def test_time_step_is_a_validated_scenario_field():
    s = LoadScenario(scenario_text="{simulation: {time_step: 0.002}}")
    assert MakeGropStation(s).plant.time_step() == 0.002
    with pytest.raises(ScenarioError, match="simulation.time_step"):
        LoadScenario(scenario_text="{simulation: {time_step: 0.5}}")
    with pytest.raises(ScenarioError, match="simulation.object"):
        LoadScenario(scenario_text="{simulation: {object: anvil}}")


def test_base_servo_is_drakes_pid_with_the_stated_gains(station):
    _, st = station
    (pid,) = [x for x in st.GetSystems() if isinstance(x, PidController)]
    np.testing.assert_allclose(pid.get_Kp_vector(), [g[0] for g in BASE_PD_GAINS])
    np.testing.assert_allclose(pid.get_Kd_vector(), [g[1] for g in BASE_PD_GAINS])
    np.testing.assert_allclose(pid.get_Ki_vector(), 0.0)
    # The arm and the gripper are gravity-free (the controller's feed-forward).
    for m in (st.robot.arm, st.robot.gripper):
        assert not st.plant.is_gravity_enabled(m)
    assert st.plant.is_gravity_enabled(st.robot.base)


def test_base_pose_output_wraps_the_heading(station):
    _, st = station
    system = BasePoseOutput(st.plant, st.robot)
    context = system.CreateDefaultContext()
    x = np.zeros(st.plant.num_positions() + st.plant.num_velocities())
    i = st.robot.planar_joint.position_start()
    x[i:i + 3] = [1.0, 2.0, -7.73]
    system.get_input_port().FixValue(context, x)
    pose = system.get_output_port().Eval(context)
    np.testing.assert_allclose(pose, [1.0, 2.0, -7.73 + 2 * math.pi])


def test_commands_are_tracked_and_a_weld_holds_then_lets_go(station):
    _, st = station
    target = st.start + [0.3, 0.2, 0.4]
    q = Q_CARRY + [0.3, 0.0, 0.0, 0.0, 0.0, 0.2]
    context = _context(st, (IN_GRIPPER, RELEASED), base=target, q=q)
    st.set_object_pose(context, 0, st.X_WGrasp(context))
    simulator = Simulator(st, context)
    simulator.AdvanceTo(1.5)
    np.testing.assert_allclose(st.GetOutputPort("base_pose").Eval(context), target, atol=5e-3)
    np.testing.assert_allclose(st.GetOutputPort("arm_position").Eval(context), q, atol=5e-3)
    held = st.GetOutputPort("object_poses").Eval(context)[4:7]
    np.testing.assert_allclose(held, st.X_WGrasp(context).translation(), atol=1e-3)
    st.GetInputPort("grasp_command").FixValue(context, [RELEASED, RELEASED])
    assert st.update_holds(context) == ()
    simulator.AdvanceTo(2.5)
    # Released over the robot (which it never collides with): it falls to the floor.
    assert held[2] > 0.5 and st.GetOutputPort("object_poses").Eval(context)[6] < 0.05


def test_a_grasp_closes_only_near_the_gripper(station):
    _, st = station
    context = _context(st)
    # Object 0 waits on the loading table, metres from the gripper: refused, stays free.
    st.GetInputPort("grasp_command").FixValue(context, [IN_GRIPPER, RELEASED])
    assert st.update_holds(context) == (0,)
    assert list(st.active_holds(context)) == [RELEASED, RELEASED]
    # Just inside HOLD_DISTANCE of the grasp pose: taken.
    X = RigidTransform([0.0, 0.0, -0.9 * HOLD_DISTANCE]).multiply(st.X_WGrasp(context))
    st.set_object_pose(context, 0, X)
    assert st.update_holds(context) == ()
    assert list(st.active_holds(context)) == [IN_GRIPPER, RELEASED]
    # Just outside: refused.
    other = _context(st)
    st.set_object_pose(other, 0, RigidTransform([0, 0, -1.1 * HOLD_DISTANCE]).multiply(
        st.X_WGrasp(other)))
    st.GetInputPort("grasp_command").FixValue(other, [IN_GRIPPER, RELEASED])
    assert st.update_holds(other) == (0,)


def test_a_rack_hold_is_the_loading_arm_putting_the_object_in_its_slot(station):
    _, st = station
    context = _context(st)
    st.GetInputPort("grasp_command").FixValue(context, [RELEASED, IN_RACK])
    st.update_holds(context)
    assert list(st.active_holds(context)) == [RELEASED, IN_RACK]
    base = st.plant.GetBodyByName("base_link", st.robot.base)
    X_WB = st.plant.EvalBodyPoseInWorld(st.plant.GetMyContextFromRoot(context), base)
    poses = st.GetOutputPort("object_poses").Eval(context).reshape(-1, 7)
    np.testing.assert_allclose(poses[1, 4:], X_WB.multiply(X_BaseRack(1)).translation())
    Simulator(st, context).AdvanceTo(0.5)  # carried on the chassis, not fallen
    poses = st.GetOutputPort("object_poses").Eval(context).reshape(-1, 7)
    np.testing.assert_allclose(poses[1, 4:], X_WB.multiply(X_BaseRack(1)).translation(),
                               atol=2e-3)


def test_a_parked_object_is_out_of_the_dynamics_until_commanded_again(station):
    _, st = station
    # Both objects 0.3 m above the floor, beside the robot; object 0 parked, object 1 free.
    context = _context(st, (PARKED, RELEASED))
    for k in range(2):
        st.set_object_pose(context, k, RigidTransform([st.start[0] + 1.0 + 0.3 * k,
                                                       st.start[1], 0.3]))
    assert list(st.active_holds(context)) == [PARKED, RELEASED]
    assert st.plant.get_body(st.holds.bodies[0]).is_locked(st.plant.GetMyContextFromRoot(
        context))
    simulator = Simulator(st, context)
    simulator.AdvanceTo(0.5)
    z = st.GetOutputPort("object_poses").Eval(context).reshape(-1, 7)[:, 6]
    assert z[0] == pytest.approx(0.3) and z[1] < 0.05
    # Commanded free again, it falls.
    st.GetInputPort("grasp_command").FixValue(context, [RELEASED, RELEASED])
    st.update_holds(context)
    assert list(st.active_holds(context)) == [RELEASED, RELEASED]
    simulator.AdvanceTo(1.0)
    assert st.GetOutputPort("object_poses").Eval(context)[6] < 0.05


def test_bad_hold_commands_name_the_problem(station):
    _, st = station
    context = st.CreateDefaultContext()
    with pytest.raises(HoldError, match="2 objects"):
        st.set_holds(context, [0])
    with pytest.raises(HoldError, match="values must be"):
        st.set_holds(context, [0, 5])
    with pytest.raises(HoldError, match="more than one object in the gripper"):
        st.set_holds(context, [IN_GRIPPER, IN_GRIPPER])


def test_rack_slots_do_not_overlap():
    for kind, radius in (("cup", 0.04), ("plate", 0.12)):
        p = np.array([X_BaseRack(k, kind).translation() for k in range(8)])
        for i in range(8):
            for j in range(i):
                d = p[i] - p[j]
                assert np.linalg.norm(d[:2]) >= 2 * radius or abs(d[2]) >= 0.02, (kind, i, j)
        # On the chassis top behind the pedestal (x < 0.02), within its 0.42 m width.
        assert (p[:, 0] < 0.02).all() and (np.abs(p[:, 1]) + radius <= 0.21).all()


def test_station_is_the_documented_class():
    assert MakeGropStation.__doc__ and GropStation.__doc__

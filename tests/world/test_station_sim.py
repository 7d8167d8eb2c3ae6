"""The simulation station: discrete plant, default state, controllers, grasp, speed."""

import math
import time

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.analysis import Simulator

from grop_drake.world.robot import GRIPPER_BODY, Q_CARRY
from grop_drake.world.scenario import ScenarioError
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import make_environment
from grop_drake.world.station import STATION_INPUT_PORTS, STATION_OUTPUT_PORTS, MakeGropStation
from grop_drake.world.station.control import (
    BASE_PD_GAINS,
    BasePdController,
    GraspController,
    X_BaseRack,
)


@pytest.fixture(scope="module")
def station():
    s = LoadScenario()
    return s, MakeGropStation(s, make_environment(s, 3), num_objects=1)


def _hold(st, context, grasp=None):
    st.diagram.GetInputPort("base_pose_command").FixValue(context, st.start)
    st.diagram.GetInputPort("arm_position_command").FixValue(context, Q_CARRY)
    if grasp is not None:
        st.diagram.GetInputPort("grasp_command").FixValue(context, grasp)


def test_ports_and_default_state(station):
    s, st = station
    for name in STATION_INPUT_PORTS:
        assert st.diagram.HasInputPort(name)
    for name in STATION_OUTPUT_PORTS:
        assert st.diagram.HasOutputPort(name)
    assert st.plant.time_step() == s.simulation.time_step > 0
    context = st.diagram.CreateDefaultContext()
    np.testing.assert_allclose(st.diagram.GetOutputPort("base_pose").Eval(context),
                               s.robot_start)
    np.testing.assert_allclose(st.diagram.GetOutputPort("arm_position").Eval(context), Q_CARRY)
    # The object waits on the loading table.
    pose = st.diagram.GetOutputPort("object_poses").Eval(context)
    assert pose.shape == (7,) and pose[6] == pytest.approx(0.75, abs=0.01)


def test_time_step_is_a_validated_scenario_field():
    s = LoadScenario(scenario_text="{simulation: {time_step: 0.002}}")
    assert MakeGropStation(s).plant.time_step() == 0.002
    with pytest.raises(ScenarioError, match="simulation.time_step"):
        LoadScenario(scenario_text="{simulation: {time_step: 0.5}}")
    with pytest.raises(ScenarioError, match="simulation.object"):
        LoadScenario(scenario_text="{simulation: {object: anvil}}")


def test_one_simulated_second_is_fast_and_holds_still(station):
    _, st = station
    context = st.diagram.CreateDefaultContext()
    _hold(st, context, [1.0])
    sc = st.diagram  # the station is the root diagram here
    st.set_object_pose(context, 0, st.X_WGrasp(context))
    simulator = Simulator(sc, context)
    start = time.perf_counter()
    simulator.AdvanceTo(1.0)
    assert time.perf_counter() - start < 10.0
    np.testing.assert_allclose(sc.GetOutputPort("base_pose").Eval(context), st.start, atol=1e-3)
    np.testing.assert_allclose(sc.GetOutputPort("arm_position").Eval(context), Q_CARRY,
                               atol=2e-3)
    # The held object stays at the grasp pose (within a millimetre).
    held = sc.GetOutputPort("object_poses").Eval(context)[4:]
    np.testing.assert_allclose(held, st.X_WGrasp(context).translation(), atol=1e-3)


def test_commands_are_tracked_and_release_drops_the_object(station):
    _, st = station
    context = st.diagram.CreateDefaultContext()
    _hold(st, context, [1.0])
    st.set_object_pose(context, 0, st.X_WGrasp(context))
    simulator = Simulator(st.diagram, context)
    target = st.start + [0.3, 0.2, 0.4]
    q = Q_CARRY + [0.3, 0.0, 0.0, 0.0, 0.0, 0.2]
    st.diagram.GetInputPort("base_pose_command").FixValue(context, target)
    st.diagram.GetInputPort("arm_position_command").FixValue(context, q)
    simulator.AdvanceTo(1.5)
    np.testing.assert_allclose(st.diagram.GetOutputPort("base_pose").Eval(context), target,
                               atol=5e-3)
    np.testing.assert_allclose(st.diagram.GetOutputPort("arm_position").Eval(context), q,
                               atol=5e-3)
    z_held = st.diagram.GetOutputPort("object_poses").Eval(context)[6]
    st.diagram.GetInputPort("grasp_command").FixValue(context, [0.0])
    simulator.AdvanceTo(2.5)
    # Released over the robot (which it never collides with): it falls to the floor (a
    # cup, 0.04 m in radius: it may come to rest on its side).
    z = st.diagram.GetOutputPort("object_poses").Eval(context)[6]
    assert z_held > 0.5 and z < 0.05


def test_base_pd_output_is_the_pd_law(station):
    _, st = station
    plant = st.plant
    system = BasePdController(plant, st.robot.planar_joint)
    context = system.CreateDefaultContext()
    x = np.zeros(plant.num_positions() + plant.num_velocities())
    iq = st.robot.planar_joint.position_start()
    iv = plant.num_positions() + st.robot.planar_joint.velocity_start()
    x[iq:iq + 3] = [1.0, 2.0, 3.0]
    x[iv:iv + 3] = [0.1, 0.0, -0.2]
    # Desired heading 3 - 2 pi + 0.1: the wrapped error is +0.1, not -6.18.
    system.GetInputPort("desired_state").FixValue(
        context, [1.1, 1.9, 3.1 - 2 * math.pi, 0.0, 0.3, 0.0])
    system.GetInputPort("state").FixValue(context, x)
    f = system.GetOutputPort("generalized_force").Eval(context)
    (kx, dx), (ky, dy), (kt, dt) = BASE_PD_GAINS
    v0 = st.robot.planar_joint.velocity_start()
    np.testing.assert_allclose(f[v0:v0 + 3],
                               [kx * 0.1 - dx * 0.1, -ky * 0.1 + dy * 0.3, kt * 0.1 + dt * 0.2],
                               rtol=1e-9)
    assert np.count_nonzero(f) == 3


def test_grasp_controller_carries_the_weight_and_lets_go(station):
    _, st = station
    plant = st.plant
    gripper = plant.GetBodyByName(GRIPPER_BODY, st.robot.gripper)
    base = plant.get_body(plant.GetBodyIndices(st.robot.base)[0])
    cup = st.objects[0]
    system = GraspController(plant, gripper, [cup], [st.X_GO], base, [X_BaseRack(0)])
    context = system.CreateDefaultContext()
    poses = [RigidTransform()] * plant.num_bodies()
    X_WG = RigidTransform([0.3, 0.2, 0.9])
    poses[int(gripper.index())] = X_WG
    poses[int(cup.index())] = X_WG.multiply(st.X_GO)
    system.GetInputPort("body_poses").FixValue(context, AbstractValue.Make(poses))
    system.GetInputPort("body_spatial_velocities").FixValue(
        context, AbstractValue.Make([SpatialVelocity.Zero()] * plant.num_bodies()))
    system.GetInputPort("grasp_command").FixValue(context, [1.0])
    forces = system.GetOutputPort("spatial_forces").Eval(context)
    weight = cup.default_mass() * 9.81
    assert [int(f.body_index) for f in forces] == [int(cup.index()), int(gripper.index())]
    np.testing.assert_allclose(forces[0].F_Bq_W.translational(), [0, 0, weight], atol=1e-9)
    np.testing.assert_allclose(forces[1].F_Bq_W.translational(), [0, 0, -weight], atol=1e-9)
    # Displaced by 1 cm: pulled back toward the grasp pose.
    poses[int(cup.index())] = RigidTransform([0.01, 0, 0]).multiply(poses[int(cup.index())])
    system.GetInputPort("body_poses").FixValue(context, AbstractValue.Make(poses))
    assert system.GetOutputPort("spatial_forces").Eval(context)[0].F_Bq_W.translational()[0] < 0
    # In the rack: carried by the base; released: no force at all.
    system.GetInputPort("grasp_command").FixValue(context, [2.0])
    assert int(system.GetOutputPort("spatial_forces").Eval(context)[1].body_index) == \
        int(base.index())
    system.GetInputPort("grasp_command").FixValue(context, [0.0])
    assert system.GetOutputPort("spatial_forces").Eval(context) == []

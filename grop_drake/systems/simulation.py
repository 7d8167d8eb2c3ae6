"""Executing plans in the simulated station: station + :class:`PlanExecutor`, and the physics
outcome of every unload.

:func:`MakeExecutionDiagram` wires a :func:`~grop_drake.world.station.MakeGropStation` with
``num_objects`` objects to a PlanExecutor (one diagram serves any number of schedules);
:func:`simulate_schedule` runs one schedule and judges each release the way the trial model
judges an unload: the seat is set iff the object comes to rest on the banquet table within
``unload_tolerance`` of the target (:data:`ON_TABLE_TOLERANCE` of the table top, upright
within :data:`MAX_TILT`). It also records robot-environment contact (the trial model
declares paths collision-free; physics says whether they touched anything).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from grop_drake.systems.plan_executor import ExecutionSchedule, PlanExecutor
from grop_drake.world.station import MakeGropStation

__all__ = ["CONTACT_CHECK_PERIOD", "ExecutionDiagram", "MAX_TILT", "MakeExecutionDiagram",
           "ON_TABLE_TOLERANCE", "SimulatedExecution", "SimulatedUnload", "simulate_schedule"]

#: A released object is on the table when its bottom is within this of the table top (m).
ON_TABLE_TOLERANCE = 0.02
#: ... and upright: its axis within this of vertical (rad).
MAX_TILT = math.radians(30.0)
#: How often (simulated s) robot-environment contact is sampled.
CONTACT_CHECK_PERIOD = 0.05


@dataclass
class ExecutionDiagram:
    """The station with a PlanExecutor driving its inputs."""

    diagram: object
    station: object
    executor: PlanExecutor
    scenario: object
    environment: object


def MakeExecutionDiagram(scenario, environment, num_objects: int, meshcat=None,
                         targets=None) -> ExecutionDiagram:
    """Station (``num_objects`` objects, optional Meshcat, cameras above ``targets``) +
    PlanExecutor, connected; the station's outputs are exported under their names."""
    station = MakeGropStation(scenario, environment, meshcat, targets=targets,
                              num_objects=num_objects)
    builder = DiagramBuilder()
    builder.AddNamedSystem("station", station.diagram)
    executor = builder.AddNamedSystem("plan_executor",
                                      PlanExecutor(num_objects, station.start))
    for name in ("base_pose_command", "arm_position_command"):
        builder.Connect(executor.GetOutputPort(name), station.diagram.GetInputPort(name))
    if num_objects:
        builder.Connect(executor.GetOutputPort("grasp_command"),
                        station.diagram.GetInputPort("grasp_command"))
    for i in range(station.diagram.num_output_ports()):
        port = station.diagram.get_output_port(i)
        builder.ExportOutput(port, port.get_name())
    diagram = builder.Build()
    diagram.set_name("grop_execution")
    return ExecutionDiagram(diagram, station, executor, scenario, environment)


@dataclass(frozen=True)
class SimulatedUnload:
    """The physics outcome of one scheduled unload.

    Attributes:
        target_name / target: The unload's target.
        kinematic_success / kinematic_reason: The trial model's verdict.
        success: The object rests on the table, upright, within tolerance of the target.
        object_pose: The released object's final [x, y, z] (None when nothing was released).
        error: Its horizontal distance to the target (m; inf when nothing was released).
        tilt: Its axis' angle from vertical (rad).
        kinematic_placed: The trial model's release point (None unless it succeeded).
    """

    target_name: str
    target: np.ndarray
    kinematic_success: bool
    kinematic_reason: str
    success: bool
    object_pose: np.ndarray | None
    error: float
    tilt: float
    kinematic_placed: np.ndarray | None


@dataclass(frozen=True)
class SimulatedExecution:
    """What the simulated station did with one schedule.

    Attributes:
        unloads: One per scheduled unload.
        sim_time: Simulated seconds.
        wall_time: Wall-clock seconds of the simulation.
        contacts: The robot-world body pairs (tables, chairs) that touched at some sampled
            time (empty: the robot touched nothing).
    """

    unloads: tuple[SimulatedUnload, ...]
    sim_time: float
    wall_time: float
    contacts: tuple[str, ...] = ()

    @property
    def robot_contact(self) -> bool:
        return bool(self.contacts)

    @property
    def seats(self) -> dict[str, bool]:
        return {u.target_name: u.success for u in self.unloads}

    @property
    def completion_rate(self) -> float:
        return sum(u.success for u in self.unloads) / len(self.unloads) if self.unloads else 1.0

    def __repr__(self) -> str:
        done = sum(u.success for u in self.unloads)
        return (f"SimulatedExecution({done}/{len(self.unloads)} seats, {self.sim_time:.1f} s "
                f"simulated in {self.wall_time:.1f} s)")


def simulate_schedule(execution_diagram: ExecutionDiagram, schedule: ExecutionSchedule, *,
                      meshcat=None, context=None) -> SimulatedExecution:
    """Runs ``schedule`` from the station's default state (objects on the loading table, or
    ``schedule.held_at_start`` in the gripper) to its end; judges every release.

    Args:
        execution_diagram: From :func:`MakeExecutionDiagram`.
        schedule: From :func:`~grop_drake.systems.plan_executor.MakeExecutionSchedule`.
        meshcat: When given (and the station was built with it), the run is recorded for
            Meshcat's animation player.
        context: A context to run in (default: a new default context).
    """
    ed = execution_diagram
    station, plant = ed.station, ed.station.plant
    context = context if context is not None else ed.diagram.CreateDefaultContext()
    ed.executor.set_schedule(ed.executor.GetMyMutableContextFromRoot(context), schedule)
    station_context = station.diagram.GetMyMutableContextFromRoot(context)
    if schedule.held_at_start is not None:
        station.set_object_pose(station_context, schedule.held_at_start,
                              station.X_WGrasp(station_context))
    simulator = Simulator(ed.diagram, context)
    simulator.Initialize()
    visualizer = _visualizer(station.diagram) if meshcat is not None else None
    if visualizer is not None:
        visualizer.StartRecording()
    contact_check = _RobotContact(station)
    plant_context = plant.GetMyContextFromRoot(context)
    start = time.perf_counter()
    touched: set[str] = set()
    t, end = 0.0, schedule.duration
    while t < end - 1e-9:
        t = min(end, t + CONTACT_CHECK_PERIOD)
        simulator.AdvanceTo(t)
        touched.update(contact_check(plant_context))
    wall = time.perf_counter() - start
    if visualizer is not None:
        visualizer.StopRecording()
        visualizer.PublishRecording()
    unloads = tuple(_judge(ed, plant_context, u) for u in schedule.unloads)
    return SimulatedExecution(unloads, float(context.get_time()), wall, tuple(sorted(touched)))


def _visualizer(diagram):
    from pydrake.geometry import MeshcatVisualizer

    for system in diagram.GetSystems():
        if isinstance(system, MeshcatVisualizer):
            return system
    return None


def _judge(ed: ExecutionDiagram, plant_context, u) -> SimulatedUnload:
    common = dict(target_name=u.target_name, target=u.target,
                  kinematic_success=u.kinematic_success, kinematic_reason=u.kinematic_reason,
                  kinematic_placed=u.kinematic_placed)
    if u.object_index is None:
        return SimulatedUnload(**common, success=False, object_pose=None, error=math.inf,
                               tilt=math.nan)
    plant = ed.station.plant
    X_WO: RigidTransform = plant.EvalBodyPoseInWorld(plant_context,
                                                     ed.station.objects[u.object_index])
    p = X_WO.translation()
    axis = X_WO.rotation().matrix()[:, 2]
    tilt = float(math.acos(float(np.clip(axis[2], -1.0, 1.0))))
    error = float(np.linalg.norm(p[:2] - u.target[:2]))
    table = ed.environment.table
    on_table = bool(table.contains_xy(p) and abs(p[2] - table.top_z) <= ON_TABLE_TOLERANCE)
    success = (on_table and tilt <= MAX_TILT
               and error <= ed.scenario.manipulation.unload_tolerance)
    return SimulatedUnload(**common, success=success, object_pose=p.copy(), error=error,
                           tilt=tilt)


class _RobotContact:
    """The robot-world contacts now: ``"bodyA / bodyB"`` names of every robot body touching a
    body that is neither the robot nor an object."""

    def __init__(self, station):
        plant = station.plant
        robot = {int(b) for m in station.robot.instances for b in plant.GetBodyIndices(m)}
        objects = {int(b.index()) for b in station.objects}
        self._plant, self._robot, self._ignore = plant, robot, robot | objects

    def __call__(self, plant_context) -> list[str]:
        results = self._plant.get_contact_results_output_port().Eval(plant_context)
        pairs = [(int(info.bodyA_index()), int(info.bodyB_index()))
                 for info in (results.point_pair_contact_info(i)
                              for i in range(results.num_point_pair_contacts()))]
        inspector = None
        for i in range(results.num_hydroelastic_contacts()):
            surface = results.hydroelastic_contact_info(i).contact_surface()
            if inspector is None:
                inspector = self._plant.EvalSceneGraphInspector(plant_context)
            pairs.append(tuple(int(self._plant.GetBodyFromFrameId(
                inspector.GetFrameId(g)).index()) for g in (surface.id_M(), surface.id_N())))
        return sorted({" / ".join(sorted(self._plant.get_body(BodyIndex(i)).scoped_name()
                                         .get_full() for i in (a, b)))
                       for a, b in pairs if (a in self._robot and b not in self._ignore)
                       or (b in self._robot and a not in self._ignore)})

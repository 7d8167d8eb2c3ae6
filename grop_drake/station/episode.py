"""An episode: the station driven by the closed-loop executor, simulated to the end.

:func:`MakeExecutionDiagram` wires a :class:`~grop_drake.station.diagram.GropStation` and a
:class:`~grop_drake.station.executor.PlanExecutor` (commands into the station, its observed
``base_pose``, ``body_poses`` and ``robot_contacts`` back) into one diagram whose input is
``plan``; build a ``GropPlanner`` into the same builder and connect its ``plan`` instead
(:func:`MakeExecutionDiagram` takes ``builder`` for that).

:func:`simulate_episode` runs it: it sets the holds of the first instant, then advances in
steps of the executor's period and after each makes the executor's ``grasp_command`` the
station's active welds (:meth:`~grop_drake.station.diagram.GropStation.update_holds`: the one
thing a system cannot do from inside the diagram), until the executor says it is done.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import MeshcatVisualizer
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from grop_drake.station.diagram import GropStation
from grop_drake.station.executor import PlanExecutor
from grop_drake.station.holds import IN_GRIPPER, PARKED
from grop_drake.station.judge import Placement
from grop_drake.station.program import ExecutionProgram

__all__ = ["EpisodeResult", "ExecutionDiagram", "MakeExecutionDiagram", "simulate_episode"]


@dataclass
class ExecutionDiagram:
    """The station with a PlanExecutor, and the diagram holding both (input ``plan``; the
    station's outputs and the executor's ``placements`` and ``status`` exported)."""

    diagram: object
    station: GropStation
    executor: PlanExecutor


def MakeExecutionDiagram(scenario, environment, num_objects: int, meshcat=None, *,
                         world=None, seed: int = 0, builder: DiagramBuilder | None = None,
                         **station_options) -> ExecutionDiagram:
    """Station (``num_objects`` objects, optional Meshcat) + PlanExecutor, connected.

    Args:
        world: The executor's planning world (default: a new TrialWorld with the objects).
        seed: The executor's plan seed (pair ``i``: ``(seed, i)``).
        builder: Build into this builder and do not export or build (connect the executor's
            ``plan`` input yourself; ``diagram`` is then None).
        station_options: For :class:`GropStation` (``camera``, ``targets``, ...).
    """
    station = GropStation(scenario, environment, meshcat, num_objects=num_objects,
                          **station_options)
    own = builder is None
    builder = DiagramBuilder() if own else builder
    builder.AddNamedSystem("station", station)
    executor = builder.AddNamedSystem("plan_executor", PlanExecutor(station, world, seed=seed))
    for name in ("base_pose_command", "arm_position_command"):
        builder.Connect(executor.GetOutputPort(name), station.GetInputPort(name))
    if num_objects:
        builder.Connect(executor.GetOutputPort("grasp_command"),
                        station.GetInputPort("grasp_command"))
    for name in ("base_pose", "body_poses", "robot_contacts"):
        builder.Connect(station.GetOutputPort(name), executor.GetInputPort(name))
    if not own:
        return ExecutionDiagram(None, station, executor)
    builder.ExportInput(executor.GetInputPort("plan"), "plan")
    for i in range(station.num_output_ports()):
        port = station.get_output_port(i)
        builder.ExportOutput(port, port.get_name())
    for name in ("placements", "status"):
        builder.ExportOutput(executor.GetOutputPort(name), name)
    diagram = builder.Build()
    diagram.set_name("grop_execution")
    return ExecutionDiagram(diagram, station, executor)


@dataclass(frozen=True)
class EpisodeResult:
    """What the station did with one plan.

    Attributes:
        placements: One per unload of the plan (:class:`~grop_drake.station.judge.Placement`).
        contacts: Every robot-world contact sampled during the episode.
        refused_grasps: ``(time, object)`` of every grasp the station refused (too far).
        sim_time: Simulated seconds.
        wall_time / cpu_time: Seconds of the simulation loop (wall clock, this process' CPU).
    """

    placements: tuple[Placement, ...]
    contacts: tuple[str, ...]
    refused_grasps: tuple[tuple[float, int], ...]
    sim_time: float
    wall_time: float
    cpu_time: float

    @property
    def seats(self) -> dict[str, bool]:
        return {p.target_name: p.success for p in self.placements}

    @property
    def completion_rate(self) -> float:
        n = len(self.placements)
        return sum(p.success for p in self.placements) / n if n else 1.0

    @property
    def robot_contact(self) -> bool:
        return bool(self.contacts)

    def __repr__(self) -> str:
        done = sum(p.success for p in self.placements)
        return (f"EpisodeResult({done}/{len(self.placements)} seats, {self.sim_time:.1f} s "
                f"simulated in {self.cpu_time:.1f} CPU-s)")


def simulate_episode(ed: ExecutionDiagram, plan, *, context=None, root=None, meshcat=None,
                    base_pose=None, max_time: float | None = None,
                    on_step=None) -> EpisodeResult:
    """Runs ``plan`` from the station's default state (objects parked on the loading table, or
    the program's ``held_at_start`` in the gripper) until the executor is done.

    Args:
        ed: From :func:`MakeExecutionDiagram`.
        plan: A GropResult, TaskMotionPlan, ScoredPlan or ExecutionProgram (fixed on the
            ``plan`` input; None when ``root`` feeds the executor's input itself).
        context: A context of ``root`` to run in (default: a new one).
        root: The diagram to simulate (default ``ed.diagram``; a diagram of your own holding
            the station and the executor).
        meshcat: When given (and the station was built with it), the run is recorded for
            Meshcat's animation player.
        base_pose: Start the base here instead of ``robot_start`` (at rest).
        max_time: Stop here at the latest (default: 120 s plus 120 s per plan step).
        on_step: Called with the executor's status after each step (progress lines).
    """
    root = ed.diagram if root is None else root
    station, executor = ed.station, ed.executor
    context = root.CreateDefaultContext() if context is None else context
    executor_context = executor.GetMyMutableContextFromRoot(context)
    if plan is not None:
        # The program, not the plan, is fixed: a fixed value is copied, a plan holds solvers.
        program = ExecutionProgram.from_plan(plan, executor.seed)
        root.GetInputPort("plan").FixValue(context, AbstractValue.Make(program))
    else:
        program = ExecutionProgram.from_plan(executor.GetInputPort("plan").Eval(
            executor_context), executor.seed)
    if base_pose is not None:
        station.set_base_pose(context, base_pose)
    holds = np.full(len(station.objects), PARKED)  # waiting: out of the dynamics
    if program.held_at_start is not None:
        k = program.held_at_start
        station.set_object_pose(context, k, station.X_WGrasp(context))
        holds[k] = IN_GRIPPER
    station.set_holds(context, holds)
    period = executor.period
    end = max_time if max_time is not None else 120.0 + 120.0 * len(program.steps)
    simulator = Simulator(root, context)
    simulator.Initialize()
    visualizer = _visualizer(station) if meshcat is not None else None
    if visualizer is not None:
        visualizer.StartRecording()
    status_port = executor.GetOutputPort("status")
    contacts_port = station.GetOutputPort("robot_contacts")
    station_context = station.GetMyContextFromRoot(context)
    touched: set[str] = set()
    refused: list[tuple[float, int]] = []
    wall, cpu = time.perf_counter(), time.process_time()
    t = context.get_time()
    while t < end - 1e-9:
        t = min(end, t + period)
        simulator.AdvanceTo(t)
        refused.extend((t, k) for k in station.update_holds(context))
        touched.update(contacts_port.Eval(station_context))
        status = status_port.Eval(executor_context)
        if on_step is not None:
            on_step(status)
        if status.done:
            break
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    if visualizer is not None:
        visualizer.StopRecording()
        visualizer.PublishRecording()
    placements = executor.GetOutputPort("placements").Eval(executor_context)
    return EpisodeResult(tuple(placements), tuple(sorted(touched)), tuple(refused),
                         float(context.get_time()), wall, cpu)


def _visualizer(diagram):
    for system in diagram.GetSystems():
        if isinstance(system, MeshcatVisualizer):
            return system
    return None


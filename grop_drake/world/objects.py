"""The objects the robot carries (``simulation.object``: a cup or a plate) and how they are held.

The same models serve the simulated station (free bodies that physics moves) and the planning
model of a closed-loop executor (obstacles once placed): :func:`AddCarriedObjects` adds them,
:func:`X_GripperObject` is where a held object sits under the gripper.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex

__all__ = ["GRASP_DEPTH", "OBJECT_URIS", "AddCarriedObjects", "X_GripperObject"]

#: Distance (m) from the TCP down to the held object's bottom: the object is held at half
#: its height (cup: 0.10 m tall, plate: 0.02 m), so it drops ``place_height`` minus this
#: onto the table when released.
GRASP_DEPTH = {"cup": 0.05, "plate": 0.01}
#: Object model files, by ``SimulationParams.object``.
OBJECT_URIS = {"cup": "package://grop_drake/cup.sdf", "plate": "package://grop_drake/plate.sdf"}
_OBJECT_BODIES = {"cup": "cup_link", "plate": "plate_link"}


def X_GripperObject(X_FlangeTcp: RigidTransform, grasp_depth: float) -> RigidTransform:
    """An upright object held top-down: its frame (bottom centre, z up) ``grasp_depth``
    below the TCP along the tool axis, with z opposite the tool axis (in the gripper body's
    frame, which is the flange's)."""
    R = RotationMatrix.MakeXRotation(math.pi)
    p = X_FlangeTcp.translation() + np.array([0.0, 0.0, grasp_depth])
    return RigidTransform(R, p)


def AddCarriedObjects(plant: MultibodyPlant, parser, kind: str, robot, count: int, *,
                      obstacles_only_for_robot: bool = False) -> list:
    """Adds ``count`` free objects of ``kind`` (named ``object_<k>``) that never collide with
    the robot (the lumped gripper has no fingers to collide with; holds are constraints).

    Args:
        obstacles_only_for_robot: The planning model's variant: the objects collide with the
            robot only (not with the world or each other), so they are obstacles of the arm's
            checks and nothing else -- and the robot-world collision check keeps its meaning.

    Returns:
        Their bodies, in order.
    """
    bodies = []
    for k in range(count):
        (instance,) = parser.AddModels(url=OBJECT_URIS[kind])
        plant.RenameModelInstance(instance, f"object_{k}")
        bodies.append(plant.GetBodyByName(_OBJECT_BODIES[kind], instance))
    if not bodies or not plant.geometry_source_is_registered():
        return bodies
    robot_set = GeometrySet([plant.GetBodyFrameIdOrThrow(b) for m in robot.instances
                             for b in plant.GetBodyIndices(m)])
    object_set = GeometrySet([plant.GetBodyFrameIdOrThrow(b.index()) for b in bodies])
    declaration = CollisionFilterDeclaration()
    if obstacles_only_for_robot:
        robot_bodies = {int(b) for m in robot.instances for b in plant.GetBodyIndices(m)}
        object_bodies = {int(b.index()) for b in bodies}
        frames = (plant.GetBodyFrameIdIfExists(BodyIndex(i)) for i in range(plant.num_bodies())
                  if i not in robot_bodies | object_bodies)
        others = GeometrySet([f for f in frames if f is not None])
        declaration.ExcludeWithin(object_set).ExcludeBetween(object_set, others)
    else:
        declaration.ExcludeBetween(robot_set, object_set)
    parser.scene_graph().collision_filter_manager().Apply(declaration)
    return bodies


"""Physical holds: SAP weld constraints between the gripper (or the carry rack) and an object.

The lumped 2F-140 has no finger joints, so a grasp is a weld of the object's frame to its grasp
pose under the gripper (:func:`~grop_drake.world.objects.X_GripperObject`), and a loaded object
rides in a slot of the carry rack on the chassis top (:func:`X_BaseRack`) by a weld to the base.
Each object has both welds, added before ``Finalize``; which one is active is a parameter of
the plant's context (``SetConstraintActiveStatus``), which no system may write from inside a
diagram -- so holds switch between simulation steps: :class:`Holds` applies a
``grasp_command`` (per object :data:`RELEASED`, :data:`IN_GRIPPER` or :data:`IN_RACK`) to a
context, and the episode runner (:func:`~grop_drake.station.episode.simulate_episode`) applies
the executor's command at every executor update.

:data:`PARKED` takes an object that nothing will move out of the dynamics (its floating body
is locked, ``RigidBody.Lock``; it stays an obstacle for the other objects): the objects that
wait on the loading table and the ones placed and at rest. Every free object resting in
contact costs the contact solver every step (measured: the 16-seat episode ran at 4.4x real
time with all of them free); objects never collide with the robot, so only another object
could move a parked one.

A grasp closes only when the object is within :data:`HOLD_DISTANCE` (and :data:`HOLD_ANGLE`)
of its grasp pose: :meth:`Holds.can_hold`; otherwise it fails and says so (the executor
reports ``grasp_failed``). A weld that closes a gap would teleport the object.

Drake activates every constraint in a new context: :meth:`Holds.apply` with no object held is
part of setting up every episode (:meth:`~grop_drake.station.diagram.GropStation.set_holds`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant

from grop_drake.errors import UserError

__all__ = ["HOLD_ANGLE", "HOLD_DISTANCE", "IN_GRIPPER", "IN_RACK", "PARKED", "RACK_SLOTS",
           "RELEASED",
           "Holds", "HoldError", "X_BaseRack", "X_WLoadedObject"]

#: ``grasp_command`` values: free, welded under the gripper, welded in its rack slot, parked
#: (at rest where it stands, its floating body locked out of the dynamics).
RELEASED, IN_GRIPPER, IN_RACK, PARKED = 0, 1, 2, 3
#: A grasp closes only with the object's frame this close to its grasp pose (m) ...
HOLD_DISTANCE = 0.01
#: ... and its axes within this angle of the grasp pose's (rad).
HOLD_ANGLE = math.radians(5.0)
#: Slots of the carry rack (objects carried at once, besides the one in the gripper).
RACK_SLOTS = 8
#: The chassis top in the base frame (m): the RMP 110 box is 0.4 m tall, centred 0.25 m up.
CHASSIS_TOP_Z = 0.45


class HoldError(UserError, ValueError):
    """A hold that cannot be made (more objects than rack slots, an unknown command)."""


def X_BaseRack(k: int, kind: str = "cup") -> RigidTransform:
    """Rack slot ``k`` in the base frame, on the chassis top behind the arm's pedestal (the
    closed-form IK reaches every slot top-down): cups in a 2 x 4 grid 0.12 m apart, plates
    (0.24 m wide) in one stack of 0.025 m shelves."""
    k = int(k) % RACK_SLOTS
    if kind == "plate":
        return RigidTransform([-0.16, 0.0, CHASSIS_TOP_Z + 0.001 + 0.025 * k])
    x = (-0.22, -0.10)[k // 4]
    y = (-0.15, -0.05, 0.05, 0.15)[k % 4]
    return RigidTransform([x, y, CHASSIS_TOP_Z + 0.001])


def X_WLoadedObject(table, k: int, count: int) -> RigidTransform:
    """Where object ``k`` of ``count`` waits on the loading table: a row along its long
    axis, 0.15 m apart, centred."""
    along = 0 if table.size[0] >= table.size[1] else 1
    offset = np.zeros(2)
    offset[along] = (k - (count - 1) / 2) * 0.15
    xy = np.asarray(table.center, dtype=float) + offset
    return RigidTransform([float(xy[0]), float(xy[1]), float(table.top_z)])


@dataclass(frozen=True)
class Holds:
    """The weld constraints of the station's objects and how to switch them.

    Attributes:
        gripper: Per object, the ConstraintIndex of its weld under the gripper.
        rack: Per object, that of its weld in its rack slot.
        X_GO: The grasp pose (object in the gripper body's frame).
        X_BR: Per object, its rack slot in the base body's frame.
        bodies: Per object, the BodyIndex of its free body (locked while parked).
    """

    gripper: tuple
    rack: tuple
    X_GO: RigidTransform
    X_BR: tuple
    bodies: tuple = ()

    @staticmethod
    def Add(plant: MultibodyPlant, gripper_body, base_body, objects: Sequence,
            X_GO: RigidTransform, kind: str) -> Holds:
        """Adds both welds of every object (before ``Finalize``)."""
        X_BR = tuple(X_BaseRack(k, kind) for k in range(len(objects)))
        grip = tuple(plant.AddWeldConstraint(gripper_body, X_GO, body, RigidTransform())
                     for body in objects)
        rack = tuple(plant.AddWeldConstraint(base_body, X_BR[k], body, RigidTransform())
                     for k, body in enumerate(objects))
        return Holds(grip, rack, X_GO, X_BR, tuple(body.index() for body in objects))

    @property
    def num_objects(self) -> int:
        return len(self.gripper)

    def apply(self, plant: MultibodyPlant, plant_context, command: Sequence[float]) -> None:
        """Makes ``command`` (one value per object) the active welds of ``plant_context``."""
        where = np.rint(np.asarray(command, dtype=float)).astype(int)
        if len(where) != self.num_objects:
            raise HoldError(f"grasp command: {len(where)} values for {self.num_objects} objects")
        if not np.isin(where, (RELEASED, IN_GRIPPER, IN_RACK, PARKED)).all():
            raise HoldError(f"grasp command: values must be {RELEASED}, {IN_GRIPPER}, "
                            f"{IN_RACK} or {PARKED}, got {where.tolist()}")
        if int(np.sum(where == IN_GRIPPER)) > 1:
            raise HoldError("grasp command: more than one object in the gripper")
        for k, w in enumerate(where):
            plant.SetConstraintActiveStatus(plant_context, self.gripper[k], bool(w == IN_GRIPPER))
            plant.SetConstraintActiveStatus(plant_context, self.rack[k], bool(w == IN_RACK))
            body = plant.get_body(self.bodies[k])
            if w == PARKED and not body.is_locked(plant_context):
                body.Lock(plant_context)
            elif w != PARKED and body.is_locked(plant_context):
                body.Unlock(plant_context)

    def active(self, plant: MultibodyPlant, plant_context) -> np.ndarray:
        """The command the context's welds stand for (one value per object)."""
        out = np.zeros(self.num_objects, dtype=int)
        for k in range(self.num_objects):
            if plant.get_body(self.bodies[k]).is_locked(plant_context):
                out[k] = PARKED
            elif plant.GetConstraintActiveStatus(plant_context, self.gripper[k]):
                out[k] = IN_GRIPPER
            elif plant.GetConstraintActiveStatus(plant_context, self.rack[k]):
                out[k] = IN_RACK
        return out

    def can_hold(self, X_WG: RigidTransform, X_WO: RigidTransform) -> bool:
        """Whether an object at ``X_WO`` is close enough to the grasp pose of a gripper at
        ``X_WG`` to be taken (:data:`HOLD_DISTANCE`, :data:`HOLD_ANGLE`)."""
        return within_hold(X_WG.multiply(self.X_GO), X_WO)


def within_hold(X_WDesired: RigidTransform, X_WO: RigidTransform) -> bool:
    """``X_WO`` within :data:`HOLD_DISTANCE` of ``X_WDesired`` and its axis within
    :data:`HOLD_ANGLE` of the desired one. The objects are bodies of revolution about their
    axis, so the turn about it is free: the weld takes the object as it is turned."""
    distance = float(np.linalg.norm(X_WO.translation() - X_WDesired.translation()))
    z, z_desired = X_WO.rotation().col(2), X_WDesired.rotation().col(2)
    angle = math.acos(float(np.clip(np.dot(z, z_desired), -1.0, 1.0)))
    return bool(distance <= HOLD_DISTANCE and angle <= HOLD_ANGLE)

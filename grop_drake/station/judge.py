"""How physics judges an unload: where the released object came to rest.

The seat is set iff the object rests on the banquet table (its bottom within
:data:`ON_TABLE_TOLERANCE` of the top, inside the top's footprint), upright (its axis within
:data:`MAX_TILT` of vertical), within ``unload_tolerance`` of the target -- the trial model's
criterion, asked of the simulated object -- and the robot touched nothing of the world during
the pair (the trial model's paths are collision-free by construction; physics says whether
they were).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

__all__ = ["MAX_TILT", "ON_TABLE_TOLERANCE", "PLACEMENT_STATUSES", "Placement",
           "judge_pose"]

#: A released object is on the table when its bottom is within this of the table top (m).
ON_TABLE_TOLERANCE = 0.02
#: ... and upright: its axis within this of vertical (rad).
MAX_TILT = math.radians(30.0)
#: Every status a placement can have: ``placed`` (on the table, upright, within tolerance),
#: ``off_target`` (on the table, upright, too far), ``tipped`` (on the table, not upright),
#: ``dropped`` (not on the table), ``not_attempted`` (nothing released; ``reason`` says why),
#: ``pending`` (not reached yet), ``held`` (released later).
PLACEMENT_STATUSES = ("placed", "off_target", "tipped", "dropped", "not_attempted",
                      "pending", "held")


def judge_pose(X_WO: RigidTransform, target: np.ndarray, table, tolerance: float
               ) -> tuple[str, float, float]:
    """``(status, horizontal error to the target (m), tilt (rad))`` of an object at rest at
    ``X_WO`` (frame at its bottom centre, z up)."""
    p = X_WO.translation()
    axis = X_WO.rotation().matrix()[:, 2]
    tilt = float(math.acos(float(np.clip(axis[2], -1.0, 1.0))))
    error = float(np.linalg.norm(p[:2] - np.asarray(target, dtype=float)[:2]))
    on_table = bool(table.contains_xy(p) and abs(p[2] - table.top_z) <= ON_TABLE_TOLERANCE)
    if not on_table:
        return "dropped", error, tilt
    if tilt > MAX_TILT:
        return "tipped", error, tilt
    return ("placed" if error <= tolerance else "off_target"), error, tilt


@dataclass(frozen=True)
class Placement:
    """One unload of an executed plan, as physics left it.

    Attributes:
        step: The unload's index in the plan.
        target_name / target: Its target.
        status: One of :data:`PLACEMENT_STATUSES`.
        reason: ``ok`` or why nothing was released (``no_goal``, ``navigation_blocked``,
            ``unreachable``, ``no_motion``, ``no_object``, ``grasp_failed``, ``not_executed``).
        object_index: The object released (None when none was).
        landed: The base pose observed when the unload was planned (None before).
        release_time: When the grasp opened (None when it did not).
        position: The object's position now (None when none was released).
        error: Its horizontal distance to the target (m; inf when none was released).
        tilt: Its axis' angle from vertical (rad; nan when none was released).
        contacts: The robot's contacts with the world sampled during this pair.
    """

    step: int
    target_name: str
    target: np.ndarray
    status: str = "pending"
    reason: str = "ok"
    object_index: int | None = None
    landed: np.ndarray | None = None
    release_time: float | None = None
    position: np.ndarray | None = None
    error: float = math.inf
    tilt: float = math.nan
    contacts: tuple[str, ...] = ()

    @property
    def success(self) -> bool:
        """The seat is set: placed, and the robot touched nothing during the pair."""
        return self.status == "placed" and not self.contacts

    @property
    def attempted(self) -> bool:
        return self.release_time is not None

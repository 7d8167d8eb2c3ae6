"""Optimization-based top-down IK with Drake (the slow, trusted reference path).

:func:`solve_top_down_ik_drake` works on any MultibodyPlant: the caller passes the TCP frame, which
generalized positions belong to the arm (the rest, e.g. the mobile base's planar coordinates, are
held at given values) and optional collision avoidance. The closed-form solver in
:mod:`grop_drake.manipulation.ur5e_ik` is the fast path and is tested against this one.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame
from pydrake.solvers import Solve
from pydrake.systems.framework import Context


def _free_mask(nq: int, arm_q_indices: Sequence[int] | np.ndarray | None) -> np.ndarray:
    """Boolean (nq,) mask of the decision variables the IK may move."""
    if arm_q_indices is None:
        return np.ones(nq, dtype=bool)
    idx = np.asarray(arm_q_indices)
    if idx.dtype == bool:
        if idx.shape != (nq,):
            raise ValueError(f"boolean arm mask must have shape ({nq},), got {idx.shape}")
        return idx.copy()
    mask = np.zeros(nq, dtype=bool)
    mask[idx.astype(int)] = True
    return mask


def solve_top_down_ik_drake(
    plant: MultibodyPlant,
    plant_context: Context,
    tcp_frame: Frame,
    p_WT: np.ndarray,
    q_seeds: Iterable[np.ndarray],
    position_tolerance: float = 1e-3,
    angle_tolerance: float = 1e-3,
    min_distance: float | None = None,
    fixed_positions: np.ndarray | None = None,
    arm_q_indices: Sequence[int] | np.ndarray | None = None,
    influence_distance_offset: float = 0.01,
) -> np.ndarray | None:
    """Solves for q that puts the TCP at ``p_WT`` with the tool z-axis pointing down (-z_W).

    Constraints: the TCP origin lies in the box ``p_WT +- position_tolerance`` (world frame);
    the angle between the tool z-axis and world -z is at most ``angle_tolerance``; the plant's
    joint limits; optionally every collision pair is at least ``min_distance`` apart; every
    generalized position that is not an arm coordinate is fixed (equality bounds) to its value in
    ``fixed_positions``. Each seed is tried in turn until a solve succeeds.

    Args:
        plant: A finalized MultibodyPlant (connected to a SceneGraph in a diagram when
            ``min_distance`` is used).
        plant_context: The plant's context (part of the diagram context when ``min_distance``
            is used). Only used for the IK's internal evaluations; it is left as it was.
        tcp_frame: Frame whose origin is the TCP and whose +z is the tool approach axis.
        p_WT: (3,) desired TCP position in the world frame.
        q_seeds: Initial guesses, each either a full (nq,) configuration or an arm-only
            configuration (as many entries as arm coordinates, in increasing index order),
            which is then completed with ``fixed_positions``.
        position_tolerance: Half-size (m) of the position box.
        angle_tolerance: Maximum angle (rad) between the tool z-axis and world -z.
        min_distance: If given, minimum signed distance (m) between all collision geometries
            (``AddMinimumDistanceLowerBoundConstraint``).
        fixed_positions: Full (nq,) configuration holding the values of the non-arm coordinates
            (e.g. the base's planar x, y, theta). Defaults to the positions in ``plant_context``.
        arm_q_indices: Indices (or an (nq,) boolean mask) of the generalized positions the IK may
            change; all others are fixed. None frees every coordinate.
        influence_distance_offset: Passed to ``AddMinimumDistanceLowerBoundConstraint``.

    Returns:
        The full (nq,) solution q, or None if no seed led to a successful solve.
    """
    nq = plant.num_positions()
    free = _free_mask(nq, arm_q_indices)
    if fixed_positions is None:
        q_fixed = plant.GetPositions(plant_context).copy()
    else:
        q_fixed = np.asarray(fixed_positions, dtype=float).reshape(nq).copy()
    p_WT = np.asarray(p_WT, dtype=float).reshape(3)

    ik = InverseKinematics(plant, plant_context, with_joint_limits=True)
    world = plant.world_frame()
    ik.AddPositionConstraint(
        tcp_frame,
        np.zeros(3),
        world,
        p_WT - position_tolerance,
        p_WT + position_tolerance,
    )
    ik.AddAngleBetweenVectorsConstraint(
        world,
        np.array([0.0, 0.0, -1.0]),
        tcp_frame,
        np.array([0.0, 0.0, 1.0]),
        0.0,
        angle_tolerance,
    )
    if min_distance is not None:
        ik.AddMinimumDistanceLowerBoundConstraint(min_distance, influence_distance_offset)
    q_vars = ik.q()
    prog = ik.get_mutable_prog()
    fixed_idx = np.flatnonzero(~free)
    if fixed_idx.size:
        vals = q_fixed[fixed_idx]
        prog.AddBoundingBoxConstraint(vals, vals, q_vars[fixed_idx])

    n_free = int(free.sum())
    for seed in q_seeds:
        seed = np.asarray(seed, dtype=float).ravel()
        if seed.size == nq:
            q0 = seed.copy()
            q0[~free] = q_fixed[~free]
        elif seed.size == n_free:
            q0 = q_fixed.copy()
            q0[free] = seed
        else:
            raise ValueError(f"seed has {seed.size} entries, expected {nq} or {n_free}")
        result = Solve(prog, q0)
        if result.is_success():
            return np.asarray(result.GetSolution(q_vars), dtype=float)
    return None

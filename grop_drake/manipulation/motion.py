"""Collision-free arm motions over Drake's SceneGraphCollisionChecker.

The base stays where it landed; arm paths live in the 6-D joint space and every state and
edge is checked by the collision checker on the full plant configuration. Planning first
tries the straight joint-space edge, then a two-edge path that turns the shoulder pan first
(cheap and usually enough, because the carry pose is folded above the base), and only then
OMPL's RRT-Connect, made deterministic per call by reseeding OMPL's seed generator and by a
budget of collision checks instead of wall-clock time.
"""

from __future__ import annotations

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from grop_drake.manipulation.collision import CollisionQueries
from grop_drake.world.ur5e_dh import Q_LOWER, Q_UPPER, V_MAX


class ArmMotionPlanner:
    """Plans collision-free arm paths for a fixed base pose.

    Args:
        checker: A SceneGraphCollisionChecker over the whole robot, or the
            :class:`~grop_drake.manipulation.collision.CollisionQueries` over one (what
            answers the checks; a bare checker is wrapped in one).
        arm_indices: Positions of the 6 arm joints in the checker's plant q.
        edge_step: Joint-space step (rad) of the RRT's state validity resolution (edges are
            checked at the checker's own ``edge_step_size``).
    """

    def __init__(self, checker, arm_indices: np.ndarray, edge_step: float = 0.05):
        self.collision = (checker if isinstance(checker, CollisionQueries)
                          else CollisionQueries(checker))
        self.checker = self.collision.checker
        self.arm_indices = np.asarray(arm_indices, dtype=int)
        self.edge_step = float(edge_step)
        self._q = None

    def set_base(self, q_full: np.ndarray) -> None:
        """Sets the full plant configuration that the arm's joints are written into."""
        self._q = np.array(q_full, dtype=float, copy=True)

    def full(self, q_arm: np.ndarray) -> np.ndarray:
        q = self._q.copy()
        q[self.arm_indices] = q_arm
        return q

    def config_free(self, q_arm: np.ndarray) -> bool:
        return self.collision.config_free(self.full(q_arm))

    def edge_free(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        """True if the straight joint-space edge qa -> qb is collision-free.

        Sampled as the checker samples it, at its ``edge_step_size`` (Euclidean joint
        distance; the base coordinates are equal at both ends, so only the arm moves).
        """
        return self.collision.edge_free(self.full(qa), self.full(qb))

    def path_free(self, waypoints: list[np.ndarray]) -> bool:
        return all(self.edge_free(a, b) for a, b in zip(waypoints[:-1], waypoints[1:], strict=True))

    def plan_simple(self, q_start: np.ndarray, q_goal: np.ndarray) -> list[np.ndarray] | None:
        """The straight edge, or the shoulder-pan-first two-edge path, if collision-free.

        Turning the pan first clears the table edge when the arm starts folded above the
        base; both are cheap, so callers try them on every IK branch before any RRT.
        """
        q_start = np.asarray(q_start, dtype=float)
        q_goal = np.asarray(q_goal, dtype=float)
        if self.edge_free(q_start, q_goal):
            return [q_start, q_goal]
        q_turn = q_start.copy()
        q_turn[0] = q_goal[0]
        if self.config_free(q_turn) and self.path_free([q_start, q_turn, q_goal]):
            return [q_start, q_turn, q_goal]
        return None

    def plan(self, q_start: np.ndarray, q_goal: np.ndarray, seed: int,
             max_checks: int = 4000) -> list[np.ndarray] | None:
        """A collision-free joint-space path (list of waypoints) or None.

        Args:
            q_start, q_goal: Arm configurations (both assumed collision-free).
            seed: Seeds the RRT-Connect fallback (deterministic given the seed).
            max_checks: Budget of collision checks for RRT-Connect (0: no RRT).
        """
        simple = self.plan_simple(q_start, q_goal)
        if simple is not None or max_checks <= 0:
            return simple
        path = self._rrt_connect(np.asarray(q_start, dtype=float),
                                 np.asarray(q_goal, dtype=float), seed, max_checks)
        return None if path is None else self._shortcut(path)

    def _rrt_connect(self, q_start, q_goal, seed: int, max_checks: int):
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou

        ou.setLogLevel(ou.LogLevel.LOG_NONE)
        # OMPL draws every sampler's seed from one global generator; reseeding it here makes
        # this call's samples a function of `seed` alone, whatever ran before in the process.
        ou.RNG.setSeed(int(seed) % (2**31 - 2) + 1)
        space = ob.RealVectorStateSpace(6)
        bounds = ob.RealVectorBounds(6)
        for i in range(6):
            lo = max(Q_LOWER[i], min(q_start[i], q_goal[i]) - np.pi)
            hi = min(Q_UPPER[i], max(q_start[i], q_goal[i]) + np.pi)
            bounds.setLow(i, lo)
            bounds.setHigh(i, hi)
        space.setBounds(bounds)
        setup = og.SimpleSetup(space)
        checks = [0]

        def valid(state) -> bool:
            checks[0] += 1
            return self.config_free(np.array([state[i] for i in range(6)]))

        setup.setStateValidityChecker(valid)
        setup.getSpaceInformation().setStateValidityCheckingResolution(
            self.edge_step / space.getMaximumExtent())
        start, goal = space.allocState(), space.allocState()
        for i in range(6):
            start[i] = float(q_start[i])
            goal[i] = float(q_goal[i])
        setup.setStartAndGoalStates(start, goal)
        planner = og.RRTConnect(setup.getSpaceInformation())
        planner.setRange(0.5)
        setup.setPlanner(planner)
        solved = setup.solve(ob.PlannerTerminationCondition(lambda: checks[0] > max_checks))
        if not solved or not setup.haveExactSolutionPath():
            return None
        path = setup.getSolutionPath()
        return [np.array([path.getState(k)[i] for i in range(6)])
                for k in range(path.getStateCount())]

    def _shortcut(self, path: list[np.ndarray]) -> list[np.ndarray]:
        """Greedy deterministic shortcutting (longest collision-free jump first)."""
        out = [path[0]]
        i = 0
        while i < len(path) - 1:
            j = len(path) - 1
            while j > i + 1 and not self.edge_free(path[i], path[j]):
                j -= 1
            out.append(path[j])
            i = j
        return out


def MakeArmTrajectory(waypoints: list[np.ndarray], velocity_scale: float = 0.5,
                start_time: float = 0.0) -> PiecewisePolynomial:
    """A piecewise-linear joint trajectory through the waypoints.

    Each segment lasts as long as its slowest joint needs at ``velocity_scale * V_MAX``.
    """
    Q = np.asarray(waypoints, dtype=float)
    dt = np.max(np.abs(np.diff(Q, axis=0)) / (velocity_scale * V_MAX), axis=1)
    dt = np.maximum(dt, 1e-3)
    times = start_time + np.concatenate([[0.0], np.cumsum(dt)])
    return PiecewisePolynomial.FirstOrderHold(times, Q.T)

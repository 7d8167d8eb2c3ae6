"""Configuration and edge collision checks with a SceneGraphCollisionChecker's meaning, answered
by SceneGraph's boolean ``HasCollisions`` query.

Why: a trial's checks are almost all "is this configuration / this straight joint-space edge
free?" (profiled in the ground-truth heatmaps: ``CheckEdgeCollisionFree`` and
``CheckConfigCollisionFree`` took 55 % of the time). Drake's checker answers each one with
``ComputeSignedDistancePairwiseClosestPoints`` (witness points and distances for every candidate
pair, then its own body-pair filter); ``HasCollisions`` stops at the first penetrating pair and
computes no distances: measured here, 5-10x faster on a colliding configuration, 1.2x on a free
one, 1.4x on a free carry -> place edge (``python -m experiments.bench_collision`` times whole
heatmaps, where most checks are free: 1.03-1.2x).

The two agree exactly when every pair SceneGraph would collide is a pair the checker considers:
each candidate geometry pair involves a robot body, is not filtered by the checker's body
filter matrix, and the checker's padding is zero. :class:`CollisionQueries` verifies that
once, on construction, from the checker's own filter matrix, and otherwise answers with the
checker (``fast`` is False then). The only remaining difference is a pair at distance exactly
zero (touching: a collision for the checker, "distance <= padding", not a penetration for
``HasCollisions``), a set of configurations of measure zero. Edges are sampled exactly as
``CollisionChecker::CheckContextEdgeCollisionFree`` does (q2 first, then
``step / num_steps`` for ``step < num_steps``, ``num_steps = max(1, ceil(d / edge_step))``
with the checker's own distance and interpolation), so both visit the same configurations.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CollisionQueries"]


class CollisionQueries:
    """``config_free(q)`` / ``edge_free(q1, q2)`` over the checker's plant configuration q.

    Args:
        checker: A Drake ``SceneGraphCollisionChecker`` (its model, filters, padding, edge
            step, distance and interpolation are the definition being answered).
        use_scene_graph_query: False answers every query with the checker itself (the
            reference, used by tests to show the two agree).

    Attributes:
        fast: True if queries go to ``HasCollisions`` (the checker's semantics were verified
            to match), False if they go to the checker.
        checker: The checker.
    """

    def __init__(self, checker, *, use_scene_graph_query: bool = True):
        self.checker = checker
        model = checker.model()
        self._plant = model.plant()
        scene_graph = model.scene_graph()
        # A context of our own: nothing else writes positions into it between queries.
        self._context = model.CreateDefaultContext()
        self._plant_context = self._plant.GetMyMutableContextFromRoot(self._context)
        self._scene_graph_context = scene_graph.GetMyContextFromRoot(self._context)
        self._query_port = scene_graph.get_query_output_port()
        self.edge_step = float(checker.edge_step_size())
        self.fast = bool(use_scene_graph_query) and self._same_meaning()

    def __repr__(self) -> str:
        mode = "HasCollisions" if self.fast else "checker"
        return f"CollisionQueries({mode}, edge_step={self.edge_step:g})"

    def _same_meaning(self) -> bool:
        """True if a configuration has a SceneGraph collision iff the checker sees one."""
        checker = self.checker
        if checker.GetLargestPadding() != 0.0:
            return False
        query = self._query_port.Eval(self._scene_graph_context)
        inspector = query.inspector()
        plant = self._plant
        for id_a, id_b in inspector.GetCollisionCandidates():
            body_a = plant.GetBodyFromFrameId(inspector.GetFrameId(id_a))
            body_b = plant.GetBodyFromFrameId(inspector.GetFrameId(id_b))
            if body_a is None or body_b is None:
                return False
            if not (checker.IsPartOfRobot(body_a) or checker.IsPartOfRobot(body_b)):
                return False  # an environment-environment pair the checker never reports
            if checker.IsCollisionFilteredBetween(body_a, body_b):
                return False  # a pair the checker ignores
        return True

    def config_free(self, q: np.ndarray) -> bool:
        """True if the full plant configuration ``q`` is collision-free."""
        if not self.fast:
            return bool(self.checker.CheckConfigCollisionFree(q))
        q = np.asarray(q, dtype=float)
        if not np.all(np.isfinite(q)):
            raise ValueError(f"configuration must be finite, got {q}")
        self._plant.SetPositions(self._plant_context, q)
        return not self._query_port.Eval(self._scene_graph_context).HasCollisions()

    def edge_free(self, q1: np.ndarray, q2: np.ndarray) -> bool:
        """True if every configuration the checker samples on the edge q1 -> q2 is free."""
        if not self.fast:
            return bool(self.checker.CheckEdgeCollisionFree(q1, q2))
        q1 = np.asarray(q1, dtype=float)
        q2 = np.asarray(q2, dtype=float)
        if not np.all(np.isfinite(q1)):
            raise ValueError(f"configuration must be finite, got {q1}")
        if not self.config_free(q2):
            return False
        checker = self.checker
        distance = float(checker.ComputeConfigurationDistance(q1, q2))
        num_steps = int(max(1.0, math.ceil(distance / self.edge_step)))
        for step in range(num_steps):
            q = checker.InterpolateBetweenConfigurations(q1, q2, step / num_steps)
            if not self.config_free(q):
                return False
        return True

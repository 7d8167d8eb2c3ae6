"""Motion-level costs Cst(Plnr^m(a)) of GROP's actions, in seconds of execution time.

* Navigation ``a^n_{l,l'}``: geodesic base-path length on the inflated occupancy map (the
  length of the Navigator's grid path) divided by ``NavigationParams.velocity``; a ``stay``
  costs 0 and an unreachable goal costs inf.
* Unload ``a^m_{o,l'}`` (``manipulation="planned"``, default): the duration of the unload
  arm trajectory (carry -> pre-place -> place) that the trial machinery plans at the sampled
  goal x' with base-placement noise switched off (:class:`NominalUnloads`). Measured at a
  few ms per goal, and cached per (target, goal), so affordable. Where no nominal unload
  exists at x' the constant ``unload_duration`` is used (the feasibility term already
  penalises such goals). ``"constant"`` uses ``unload_duration`` always (1.7 s: the median
  planned unload duration over 229 successful noise-free unloads, 6 environments); ``"none"``
  makes manipulation free (the paper's real-robot example, cost = distance / velocity).
* Load (at the loading table): the constant ``load_duration`` (no arm model of the loading
  table's other robot is planned; it is the same for every plan, so it never changes a
  ranking).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from grop_drake.planning.targets import target_key
from grop_drake.trials.trial import TrialOutcome, TrialWorld, cached_trial

__all__ = ["MANIPULATION_COST_MODES", "CostModel", "NominalUnloads", "pose_key"]

MANIPULATION_COST_MODES = ("planned", "constant", "none")


@dataclass(frozen=True)
class CostModel:
    """Cst: seconds of execution time per action.

    Attributes:
        velocity: Base speed (m/s).
        manipulation: ``planned`` | ``constant`` | ``none`` (see the module docstring).
        unload_duration: Constant unload duration (s), and the ``planned`` fallback.
        load_duration: Duration of one load at the loading table (s).
    """

    velocity: float = 0.6
    manipulation: str = "planned"
    unload_duration: float = 1.7
    load_duration: float = 1.7

    def __post_init__(self) -> None:
        if not self.velocity > 0:
            raise ValueError(f"velocity must be > 0, got {self.velocity}")
        if self.manipulation not in MANIPULATION_COST_MODES:
            raise ValueError(f"manipulation must be one of {MANIPULATION_COST_MODES}, got "
                             f"{self.manipulation!r}")
        if self.unload_duration < 0 or self.load_duration < 0:
            raise ValueError("durations must be >= 0")

    @classmethod
    def from_scenario(cls, scenario, **changes) -> CostModel:
        """The cost model with the scenario's navigation velocity (``changes`` override)."""
        return cls(**{"velocity": scenario.navigation.velocity, **changes})

    def __repr__(self) -> str:
        return (f"CostModel(v={self.velocity:g} m/s, manip={self.manipulation}, "
                f"unload={self.unload_duration:g} s, load={self.load_duration:g} s)")

    @property
    def plans_unloads(self) -> bool:
        """True when unload costs need a planned arm trajectory."""
        return self.manipulation == "planned"

    def navigation_cost(self, distance: float) -> float:
        """Seconds to drive ``distance`` metres (inf stays inf)."""
        return float(distance) / self.velocity if math.isfinite(distance) else math.inf

    def load_cost(self) -> float:
        """Seconds of one load."""
        return 0.0 if self.manipulation == "none" else self.load_duration

    def unload_cost(self, nominal: TrialOutcome | None) -> float:
        """Seconds of one unload, given the nominal (noise-free) unload at the goal."""
        if self.manipulation == "none":
            return 0.0
        if self.manipulation == "planned" and nominal is not None and nominal.success:
            return nominal.arm_duration
        return self.unload_duration


def pose_key(pose: np.ndarray) -> tuple[int, int, int]:
    """Non-negative integer key of a base pose (mm, mm, mrad) for caches and seeds."""
    p = np.asarray(pose, dtype=float).reshape(-1)
    return (int(round(p[0] * 1000.0)) + 1_000_000, int(round(p[1] * 1000.0)) + 1_000_000,
            int(round(math.remainder(p[2], 2 * math.pi) * 1000.0)) + 10_000)


class NominalUnloads:
    """Unload motions planned at exact goals (noise off), cached per (target, goal).

    The trial machinery is reused with ``noise=False``. The motion planner's seed is
    ``(*target_key, *pose_key)``, a function of the ids only.

    Args:
        world: The environment's trial world.
    """

    def __init__(self, world: TrialWorld):
        #: The world this planner was made for.
        self.source = world
        self._cache: dict[tuple, TrialOutcome] = {}

    def __repr__(self) -> str:
        return f"NominalUnloads({len(self._cache)} cached)"

    def __call__(self, target: np.ndarray, goal: np.ndarray) -> TrialOutcome:
        """The noise-free unload outcome of aiming at ``goal`` for ``target``."""
        key = (*target_key(target), *pose_key(goal))
        hit = self._cache.get(key)
        if hit is None:
            goal = np.asarray(goal, dtype=float)
            # start=goal: only the unload matters here, not whether x^init reaches the goal.
            hit = cached_trial(self.source, target, goal, key, start=goal, noise=False)
            self._cache[key] = hit
        return hit

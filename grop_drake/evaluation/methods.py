"""The methods a study compares: one registry entry each (planner, Psi, label, colour).

=============  ==========================  ===========  ==================  =================
method         ranks by                    Psi          navigation goals    ties
=============  ==========================  ===========  ==================  =================
grop           U = R F - C                 FCN          Smp, p ~ h          planner order
grop_sharp     U = R F - C                 FCN          sharper Smp (ours)  planner order
fcn_planning   U = R F - C                 FCN          random close        planner order
dvh            F (ignores cost)            FCN          random close        seeded random
petlon         -C (ignores feasibility)    uniform 1    random close        planner order
satisficing    nothing (arbitrary plan)    uniform 1    random close        seeded random
grop_replan    U, re-planned after every   FCN          Smp, p ~ h          planner order
               attempt (ours)
grop_oracle    U (diagnostic)              Monte Carlo  Smp, p ~ h          planner order
grop_refined   U = R F - C                 FCN          argmax h, refined   planner order
                                                        off the grid
grop_irm       U = R F - C                 IRM (no      argmax h, refined   planner order
                                           learning)    off the grid
petlon_stand-  -C (ignores feasibility)    uniform 1    standoff (no        planner order
off                                                     learning)
grop_cali-     U = R F - C, F from the     FCN          argmax h (as        planner order
brated         calibrated Fea^t                         grop_sharp)
=============  ==========================  ===========  ==================  =================

``grop_calibrated`` is ``grop_sharp`` with every Fea^t passed through the
checkpoint's task-level calibration ``g`` (fitted on calibration seeds, stored beside the
checkpoint: :mod:`grop_drake.learning.fea_calibration`), so U ranks by an F that estimates the
chosen goals' true success; it needs a checkpoint with a calibration for the world (each
shipped family's checkpoint has one for its family, a variant of a family has none), so the
registry-wide default lists of the benchmarks and the R sweep leave it out (``--methods`` /
``--variants`` add it).

``grop_irm`` and ``petlon_standoff`` are the no-learning rivals: GROP with the
inverse-reachability Psi (:mod:`grop_drake.planning.reachability`) and PETLON's plan rule with
the standoff goal rule (:mod:`grop_drake.planning.goals.standoff`).

"All baselines select navigation goals by randomly sampling an obstacle-free position that is
close to the unloading position": a uniformly random cell of ``near(t, side)``'s region within
``reach_radius`` of the target whose exact base footprint is collision-free
(:class:`~grop_drake.planning.config.RandomCloseGoals`). Satisficing and DVH choose among
equally scored plans arbitrarily (a seeded permutation); DVH's F depends on the sides only, so
many plans tie and DVH does not avoid long drives.

Adding a method is one :class:`Method` in :data:`METHODS`; nothing downstream switches on
method names.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from grop_drake.planning.config import (
    HeatmapGoals,
    PlannerConfig,
    RandomCloseGoals,
    StandoffGoals,
)
from grop_drake.planning.evaluators import FeasibilityEvaluator

__all__ = ["METHODS", "NO_LEARNING_METHODS", "Method", "Psi", "get_method", "method_names",
           "select_psi"]


class Psi(enum.Enum):
    """Where a method's feasibility heatmaps come from."""

    #: The trained FCN on the rendered top-down image (Eq. 3).
    LEARNED = "learned"
    #: One value everywhere: "all actions share the same feasibility" (no FCN).
    UNIFORM = "uniform"
    #: Monte-Carlo ground truth of the study's trials (a diagnostic upper reference).
    ORACLE = "oracle"
    #: The inverse-reachability map with the environment's known obstacles (no learning,
    #: :class:`~grop_drake.planning.reachability.IrmEvaluator`).
    IRM = "irm"


@dataclass(frozen=True)
class Method:
    """A planning method of the studies.

    Attributes:
        name: Registry key and record label.
        label: Display name.
        color: Matplotlib colour.
        planner: The planner configuration (a study's R: :meth:`~.run.RunSpec.with_success_bonus`).
        psi: Where the heatmaps come from.
        closed_loop: Re-plan after every unload attempt (:class:`~grop_drake.planning.
            replanning.ClosedLoopGrop`) instead of executing p* open loop.
        baseline: One of the paper's four baselines.
        grop_variant: A GROP method whose paired difference to the baselines is reported.
        diagnostic: Not a method one would deploy (drawn dashed, left out of claims).
        no_learning: A rival that uses no learned model (the comparison "does the
            learning pay?").
    """

    name: str
    label: str
    color: str
    planner: PlannerConfig
    psi: Psi = Psi.LEARNED
    closed_loop: bool = False
    baseline: bool = False
    grop_variant: bool = False
    diagnostic: bool = False
    no_learning: bool = False

    @property
    def uses_fcn(self) -> bool:
        return self.psi is Psi.LEARNED


#: The sharper goal selector of ``grop_sharp`` (chosen on calibration seeds, BUILD-notes.md):
#: the argmax of the FCN heatmap over the side's obstacle-free poses.
SHARP_GOALS = HeatmapGoals(power=math.inf)
#: The argmax refined off the label grid (radius chosen on calibration seeds, BUILD-notes.md
#: "No-learning rivals, goals off the grid": 0.25 m for both the FCN and the IRM, of
#: 0 / 0.0625 / 0.125 / 0.25 m).
REFINED_GOALS = HeatmapGoals(power=math.inf, refine_radius=0.25, refine_step=0.03125)

#: Every method, in plotting order.
METHODS: dict[str, Method] = {m.name: m for m in (
    Method("grop", "GROP", "tab:red", PlannerConfig(name="grop"), grop_variant=True),
    Method("grop_sharp", "GROP-sharp", "tab:brown",
           PlannerConfig(name="grop_sharp", goals=SHARP_GOALS), grop_variant=True),
    Method("satisficing", "Satisficing", "tab:gray",
           PlannerConfig(name="satisficing", objective="none", goals=RandomCloseGoals(),
                         tie_break="random"), psi=Psi.UNIFORM, baseline=True),
    Method("petlon", "PETLON", "tab:blue",
           PlannerConfig(name="petlon", objective="cost", goals=RandomCloseGoals()),
           psi=Psi.UNIFORM, baseline=True),
    Method("dvh", "DVH", "tab:green",
           PlannerConfig(name="dvh", objective="feasibility", goals=RandomCloseGoals(),
                         tie_break="random"), baseline=True),
    Method("fcn_planning", "FCN-Planning", "tab:orange",
           PlannerConfig(name="fcn_planning", goals=RandomCloseGoals()), baseline=True),
    Method("grop_replan", "GROP-replan", "tab:purple", PlannerConfig(name="grop"),
           closed_loop=True, grop_variant=True),
    Method("grop_oracle", "GROP (oracle Psi)", "black", PlannerConfig(name="grop_oracle"),
           psi=Psi.ORACLE, diagnostic=True),
    Method("grop_refined", "GROP-refined", "tab:pink",
           PlannerConfig(name="grop_refined", goals=REFINED_GOALS), grop_variant=True),
    Method("grop_irm", "GROP-IRM", "tab:olive",
           PlannerConfig(name="grop_irm", goals=REFINED_GOALS), psi=Psi.IRM, no_learning=True),
    Method("petlon_standoff", "PETLON-standoff", "tab:cyan",
           PlannerConfig(name="petlon_standoff", objective="cost", goals=StandoffGoals()),
           psi=Psi.UNIFORM, no_learning=True),
    Method("grop_calibrated", "GROP-calibrated", "darkred",
           PlannerConfig(name="grop_calibrated", goals=SHARP_GOALS, calibrated_fea=True),
           grop_variant=True),
)}


#: The no-learning rivals, in registry order.
NO_LEARNING_METHODS = tuple(n for n, m in METHODS.items() if m.no_learning)


def method_names(*, diagnostic: bool = True) -> list[str]:
    """The registered method names (optionally without the diagnostics), in registry order."""
    return [n for n, m in METHODS.items() if diagnostic or not m.diagnostic]


def get_method(name: str) -> Method:
    """The method called ``name``.

    Raises:
        KeyError: an unknown name (the message lists the known ones).
    """
    try:
        return METHODS[name]
    except KeyError:
        raise KeyError(f"unknown method {name!r}; known: {', '.join(METHODS)}") from None


def select_psi(method: Method, *, learned: FeasibilityEvaluator | None = None,
               uniform: FeasibilityEvaluator | None = None,
               irm: FeasibilityEvaluator | None = None,
               oracle: FeasibilityEvaluator | None = None) -> FeasibilityEvaluator:
    """The Psi ``method`` plans with, from those the caller has: the one rule every planner
    call site uses (a study worker, a benchmark, the scale study), so no method silently plans
    with another method's heatmaps.

    Raises:
        ValueError: the method's Psi was not given.
    """
    psi = {Psi.LEARNED: learned, Psi.UNIFORM: uniform, Psi.IRM: irm,
           Psi.ORACLE: oracle}[method.psi]
    if psi is None:
        raise ValueError(f"method {method.name!r} plans with the {method.psi.value} Psi, "
                         f"which this caller did not provide")
    return psi

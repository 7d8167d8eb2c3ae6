"""World calibration on the paper's baselines: candidate worlds, their stages, the score and
the branch-and-bound that decides which worlds get the expensive part (never GROP).

The paper leaves open where targets lie, how many chairs stand where, the landing noise and
what the baselines' "close to the unloading position" means. The procedure
(:func:`~.procedure.calibrate`; command ``experiments.calibrate_world``) picks them so
that PETLON and DVH land near the paper's Table I completion (:data:`PAPER_TARGETS`, the same
at every velocity). GROP is never run and its numbers never enter the score.

* A :class:`CandidateWorld` is everything but the baselines' reach radius; it is written out
  in full as overrides on top of :data:`BASE_SCENARIO` (``banquet_original``, the world
  before the calibration), so the procedure reproduces whatever the shipped defaults are.
  A *candidate* is (world, reach radius).
* Screen A (:func:`stage_worlds`): target placement {uniform, seats} x sigma_xy
  {0.05, 0.10} m, the rest as in :data:`BASELINE_WORLD`; screen B, around the best PETLON
  match so far, one change at a time: chairs {2-6, 5-14}, chair seat-edge gap 0.30-0.50 m,
  and the seat targets' edge offsets {0.10-0.30, 0.20-0.45} m (uniform: edge margin
  {0.05, 0.20} m). Every world runs at every reach radius (:data:`DEFAULT_RADII`).
* Score of a candidate: ``|PETLON - 0.63| + |DVH - 0.73|`` of the completion rates averaged
  over environments (:func:`summarize_candidate`); standard errors are clustered (the spread
  of the environment means over sqrt(#envs): tasks of one environment are not independent),
  the task-level one is reported too. ``score >= bound = |PETLON - 0.63|``, and PETLON never
  reads Psi, so screens are PETLON-only and :func:`branch_and_bound` gives DVH (which needs
  Monte-Carlo ground truth) only to worlds whose bound can still beat the best score.
* Seeds have their own namespace: environments ``SeedSequence((CALIB_ENV_TAG, seed, e))``
  (:func:`calibration_environment_seed`; neither the dataset's 0xE7A1 nor the evaluation's
  ``EVAL_ENV_TAG``), tasks under the study name :data:`STUDY` with root seeds >=
  :data:`MIN_ROOT_SEED`, ground-truth trials under ``CALIB_GT_TAG``
  (:mod:`~.oracle`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from grop_drake.evaluation.paper import PAPER_TABLE1
from grop_drake.evaluation.store import StudyError
from grop_drake.evaluation.tasks import MIN_ROOT_SEED, seed_of
from grop_drake.studies.calibration.oracle import CalibrationRecord
from grop_drake.world.scenario import Scenario
from grop_drake.world.scenario_io import (
    WORLD_PARAMETERS,
    LoadScenario,
    parameter_overrides,
    scenario_values,
    with_overrides,
)

__all__ = ["BASELINE_WORLD", "BASE_SCENARIO", "CALIBRATION_METHODS", "CALIB_ENV_TAG",
           "DEFAULT_RADII", "INCUMBENT", "MIN_ROOT_SEED", "PAPER_TARGETS", "PLACEMENTS",
           "REPLACE_Z", "STAGES", "STUDY", "Decision", "decide",
           "CalibrationError", "CandidateResult", "CandidateSummary", "CandidateWorld",
           "MethodStats", "Selection", "branch_and_bound", "calibration_environment_seed",
           "candidate_id", "stage_worlds", "summarize_candidate"]

STUDY = "calibrate_world"
CALIB_ENV_TAG = 0xCA11E
#: The scenario every candidate world is written on top of: the world before calibration.
BASE_SCENARIO = "banquet_original"
#: The baselines the score is made of (never GROP).
CALIBRATION_METHODS = ("petlon", "dvh")
PLACEMENTS = ("uniform", "seats")
DEFAULT_RADII = (0.85, 0.95, 1.05)
STAGES = ("A", "B")
#: The stage label of the incumbent: the shipped default world (``LoadScenario()``), screened
#: after the stages so a rerun compares its candidates with the world they would replace.
INCUMBENT = "incumbent"
#: The best candidate replaces the incumbent only if the incumbent's score is higher by more
#: than this many standard errors of the difference (:func:`decide`).
REPLACE_Z = 2.0


def _table1_completion(method: str) -> float:
    values = {cr for cr, _ in PAPER_TABLE1[method].values()}
    if len(values) != 1:
        raise AssertionError(f"Table I's {method} completion differs between velocities")
    return values.pop()


#: Table I of the paper: completion rate (every velocity) of the calibration's baselines.
PAPER_TARGETS: dict[str, float] = {m: _table1_completion(m) for m in CALIBRATION_METHODS}


class CalibrationError(StudyError):
    """Calibration settings or inputs that cannot be used (the message says which)."""


def calibration_environment_seed(seed: int, env_index: int) -> int:
    """The ``make_environment`` seed of calibration environment ``env_index``."""
    return seed_of(CALIB_ENV_TAG, seed, env_index)


# ------------------------------------------------------------------------------ worlds
def _pair(name: str, value, kind: type) -> tuple:
    try:
        out = tuple(kind(v) for v in value)
    except (TypeError, ValueError):
        raise CalibrationError(f"{name} must be two numbers, got {value!r}") from None
    if len(out) != 2:
        raise CalibrationError(f"{name} must be [low, high], got {value!r}")
    return out


@dataclass(frozen=True)
class CandidateWorld:
    """One candidate world: everything the calibration varies except the reach radius.

    Attributes:
        placement: ``targets.placement``: ``uniform`` (on the table top) or ``seats`` (place
            settings in front of the seat slots).
        edge_margin: ``targets.edge_margin`` (m; read by the uniform rule).
        edge_offset_range: ``targets.edge_offset_range`` (m; read by the seats rule).
        chairs: ``(environment.min_chairs, environment.max_chairs)``.
        gap: ``environment.edge_gap_range`` (m): chair seat centre to table edge.
        sigma_xy: ``noise.sigma_xy`` (m): the landing noise.
    """

    placement: str
    edge_margin: float
    edge_offset_range: tuple[float, float]
    chairs: tuple[int, int]
    gap: tuple[float, float]
    sigma_xy: float

    def __post_init__(self) -> None:
        # Normalised types (ids are hashes of the values), then the scenario's own checks:
        # a candidate is valid exactly when its scenario is.
        for name in ("edge_margin", "sigma_xy"):
            value = getattr(self, name)
            if isinstance(value, int | float) and not isinstance(value, bool):
                object.__setattr__(self, name, float(value))
        object.__setattr__(self, "edge_offset_range",
                           _pair("edge_offset_range", self.edge_offset_range, float))
        object.__setattr__(self, "chairs", _pair("chairs", self.chairs, int))
        object.__setattr__(self, "gap", _pair("gap", self.gap, float))
        self.scenario()

    def replace(self, **changes) -> CandidateWorld:
        """A copy with ``changes`` (validated)."""
        return dataclasses.replace(self, **changes)

    @property
    def label(self) -> str:
        """A short description, e.g. ``seats[0.20,0.45] chairs=3-10 gap=0.25-0.75 sxy=0.050``."""
        t = (f"uniform(m={self.edge_margin:.2f})" if self.placement == "uniform" else
             f"seats[{self.edge_offset_range[0]:.2f},{self.edge_offset_range[1]:.2f}]")
        return (f"{t} chairs={self.chairs[0]}-{self.chairs[1]} "
                f"gap={self.gap[0]:.2f}-{self.gap[1]:.2f} sxy={self.sigma_xy:.3f}")

    def overrides(self, reach_radius: float | None = None) -> dict[str, Any]:
        """Every field of the world (and ``baselines.reach_radius`` if given), as the nested
        scenario overrides on top of :data:`BASE_SCENARIO`."""
        out = parameter_overrides(self.to_json())
        if reach_radius is not None:
            out["baselines"] = {"reach_radius": float(reach_radius)}
        return out

    def scenario_text(self, reach_radius: float | None = None) -> str:
        """``--scenario_text`` of this world on top of ``--scenario_name banquet_original``
        (JSON, which is YAML flow syntax)."""
        return json.dumps(self.overrides(reach_radius))

    def scenario(self, reach_radius: float | None = None) -> Scenario:
        """The validated scenario (without ``reach_radius``: the base scenario's radius)."""
        return with_overrides(LoadScenario(scenario_name=BASE_SCENARIO),
                              self.overrides(reach_radius),
                              where=f"candidate world {json.dumps(self.to_json())}")

    @property
    def id(self) -> str:
        """Ten hex digits of the sha256 of :meth:`scenario_text` (no radius)."""
        return hashlib.sha256(self.scenario_text().encode()).hexdigest()[:10]

    def to_json(self) -> dict[str, Any]:
        """The world's :data:`~grop_drake.world.scenario_io.WORLD_PARAMETERS` (the fields are
        named after them)."""
        return {name: (list(v) if isinstance(v := getattr(self, name), tuple) else v)
                for name in WORLD_PARAMETERS}

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> CandidateWorld:
        """The world of a scenario (what a candidate would replace), e.g. the shipped default."""
        return cls(**scenario_values(scenario))

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> CandidateWorld:
        names = {f.name for f in dataclasses.fields(cls)}
        if not isinstance(data, Mapping) or set(data) != names:
            raise CalibrationError(f"a candidate world needs exactly the keys {sorted(names)}, "
                                   f"got {sorted(data) if isinstance(data, Mapping) else data}")
        return cls(**data)


#: The world before the calibration, spelled out (``banquet_original`` as shipped: uniform
#: targets 0.10 m from the edges, 3-10 chairs 0.25-0.75 m from the edge, sigma_xy 0.10 m; the
#: seats rule's offsets, 0.15-0.40 m, are what screen A's seat worlds start from).
BASELINE_WORLD = CandidateWorld("uniform", 0.10, (0.15, 0.40), (3, 10), (0.25, 0.75), 0.10)


def stage_worlds(stage: str, best: CandidateWorld | None = None) -> list[CandidateWorld]:
    """The worlds of a screening stage (A needs no ``best``; B varies ``best``, one field at
    a time, and leaves ``best`` itself out).

    Raises:
        CalibrationError: an unknown stage, or B without ``best``.
    """
    if stage == "A":
        return [BASELINE_WORLD.replace(placement=p, sigma_xy=s)
                for p in PLACEMENTS for s in (0.05, 0.10)]
    if stage != "B":
        raise CalibrationError(f"unknown stage {stage!r}; stages are {', '.join(STAGES)}")
    if best is None:
        raise CalibrationError(f"stage {stage} needs the best world of the previous stages")
    out = [best.replace(chairs=(2, 6)), best.replace(chairs=(5, 14)),
           best.replace(gap=(0.30, 0.50))]
    out += ([best.replace(edge_offset_range=(0.10, 0.30)),
             best.replace(edge_offset_range=(0.20, 0.45))] if best.placement == "seats" else
            [best.replace(edge_margin=0.05), best.replace(edge_margin=0.20)])
    return [w for w in out if w != best]


def candidate_id(world: CandidateWorld, radius: float) -> str:
    """``<world id>@<radius>``, e.g. ``6a3c00f8c1@0.85``."""
    return f"{world.id}@{radius:.2f}"


# ------------------------------------------------------------------------------ scoring
@dataclass(frozen=True)
class MethodStats:
    """Completion (or a paired difference) of one candidate, averaged over environments.

    Attributes:
        mean: Mean of the environment means (equal tasks per environment: the task mean).
        se_env: Clustered standard error: std of the environment means / sqrt(#envs)
            (None with one environment).
        se_task: Task-level standard error (None with one task).
        tasks: Number of tasks.
        envs: Number of environments.
        time_s: Mean execution time (s) (None for differences).
    """

    mean: float
    se_env: float | None
    se_task: float | None
    tasks: int
    envs: int
    time_s: float | None = None

    @classmethod
    def of(cls, values_by_env: Mapping[int, Sequence[float]],
           times: Sequence[float | None] | None = None) -> MethodStats:
        """From each environment's values (and the tasks' times; None entries skipped)."""
        env_means = np.array([np.mean(v) for v in values_by_env.values()], dtype=float)
        flat = np.array([x for v in values_by_env.values() for x in v], dtype=float)
        n_e, n = len(env_means), len(flat)
        if n == 0:
            raise ValueError("no values")
        known = [t for t in times or () if t is not None]
        return cls(float(env_means.mean()),
                   float(env_means.std(ddof=1) / math.sqrt(n_e)) if n_e > 1 else None,
                   float(flat.std(ddof=1) / math.sqrt(n)) if n > 1 else None, int(n), int(n_e),
                   float(np.mean(known)) if known else None)

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class CandidateSummary:
    """PETLON (and DVH) statistics of one candidate; ``score`` None for a PETLON-only
    screen, whose ``bound`` = |PETLON - 0.63| is a lower bound of the score."""

    petlon: MethodStats
    bound: float
    dvh: MethodStats | None = None
    dvh_minus_petlon: MethodStats | None = None
    score: float | None = None

    def to_json(self) -> dict[str, Any]:
        return {"petlon": self.petlon.to_json(), "bound": self.bound,
                "dvh": self.dvh.to_json() if self.dvh else None,
                "dvh_minus_petlon": self.dvh_minus_petlon.to_json()
                if self.dvh_minus_petlon else None, "score": self.score}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> CandidateSummary:
        def stats(d):
            return MethodStats(**d) if d is not None else None

        return cls(stats(data["petlon"]), float(data["bound"]), stats(data["dvh"]),
                   stats(data["dvh_minus_petlon"]), data["score"])


def summarize_candidate(records: Sequence[CalibrationRecord]) -> CandidateSummary:
    """The statistics and score of one candidate's records (one per task); DVH enters when
    every record has it."""
    if not records:
        raise ValueError("a candidate needs at least one record")

    def by_env(value) -> dict[int, list[float]]:
        out: dict[int, list[float]] = {}
        for r in records:
            out.setdefault(r.env_index, []).append(value(r))
        return out

    petlon = MethodStats.of(by_env(lambda r: r.petlon.completion_rate),
                            [r.petlon.time_s for r in records])
    bound = abs(petlon.mean - PAPER_TARGETS["petlon"])
    if not all(r.dvh is not None for r in records):
        return CandidateSummary(petlon, bound)
    dvh = MethodStats.of(by_env(lambda r: r.dvh.completion_rate),
                         [r.dvh.time_s for r in records])
    diff = MethodStats.of(by_env(lambda r: r.dvh.completion_rate - r.petlon.completion_rate))
    score = bound + abs(dvh.mean - PAPER_TARGETS["dvh"])
    return CandidateSummary(petlon, bound, dvh, diff, score)


# ------------------------------------------------------------------------------ selection
@dataclass(frozen=True)
class Selection:
    """Which worlds :func:`branch_and_bound` scored in full and why it skipped the others.

    Attributes:
        scored: World ids scored, in the order they were.
        pruned: Skipped because their bound reached the best score: they cannot beat it.
        over_budget: Skipped (bound below the best score) because the budget was spent.
        best_score: The best full score found (inf when nothing was scored).
    """

    scored: tuple[str, ...]
    pruned: tuple[str, ...]
    over_budget: tuple[str, ...]
    best_score: float


def branch_and_bound(bounds: Mapping[str, float], score: Callable[[str], float],
                     budget: int) -> Selection:
    """Scores worlds in order of their lower bound (ties: the order of ``bounds``) until
    ``budget`` are done or the next bound cannot beat the best score found.

    Args:
        bounds: World id -> lower bound of its best score (its best |PETLON - 0.63|).
        score: World id -> its best full score (runs the expensive part); must be >= the
            bound.
        budget: At most this many worlds are scored.

    Raises:
        ValueError: a score below its bound (the bound would not be one).
    """
    order = sorted(bounds, key=bounds.__getitem__)
    best, done = math.inf, []
    for wid in order:
        if len(done) >= budget or bounds[wid] >= best:
            break
        s = float(score(wid))
        if s < bounds[wid] - 1e-12:
            raise ValueError(f"world {wid}: score {s} is below its bound {bounds[wid]}")
        best = min(best, s)
        done.append(wid)
    rest = [w for w in order if w not in done]
    return Selection(tuple(done), tuple(w for w in rest if bounds[w] >= best),
                     tuple(w for w in rest if bounds[w] < best), best)


@dataclass(frozen=True)
class Decision:
    """Whether the calibration's best candidate replaces the incumbent (:func:`decide`).

    Attributes:
        incumbent: The incumbent's candidate id (the shipped world at the shipped radius), or
            None if it was not screened.
        best: The best scored candidate's id, or None.
        difference: Incumbent score minus best score (None unless both are scored).
        se: Standard error of that difference (environment-clustered, the two candidates'
            PETLON and DVH errors combined as independent).
        replace: Whether the best candidate should become the default world.
    """

    incumbent: str | None
    best: str | None
    difference: float | None
    se: float | None
    replace: bool

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Decision:
        return cls(**data)


def _score_variance(summary: CandidateSummary) -> float:
    parts = (summary.petlon, summary.dvh)
    if any(p is None or p.se_env is None for p in parts):
        return math.inf
    return sum(p.se_env ** 2 for p in parts)


def decide(incumbent: CandidateResult | None, best: CandidateResult | None) -> Decision:
    """Keep the incumbent world unless the best candidate is better beyond the noise.

    The scores are means over a few dozen environments (standard errors ~0.02 each for PETLON
    and DVH), and a new default world costs a new dataset, a new FCN and every study: the best
    candidate replaces the incumbent only if ``incumbent score - best score > REPLACE_Z * se``.
    An incumbent that was not scored in full is replaced by a different best candidate.
    """
    inc_id = incumbent.id if incumbent is not None else None
    if best is None:
        return Decision(inc_id, None, None, None, False)
    if best.id == inc_id:
        return Decision(inc_id, best.id, 0.0, None, False)
    if incumbent is None or incumbent.summary.score is None:
        return Decision(inc_id, best.id, None, None, True)
    difference = incumbent.summary.score - best.summary.score
    se = math.sqrt(_score_variance(incumbent.summary) + _score_variance(best.summary))
    return Decision(inc_id, best.id, difference, se, bool(difference > REPLACE_Z * se))


@dataclass(frozen=True)
class CandidateResult:
    """One candidate (world, reach radius) of the calibration, as reported.

    Attributes:
        stage: The screen that proposed the world (``A`` or ``B``).
        world: The world.
        radius: The baselines' reach radius (m).
        summary: Its statistics (PETLON only unless the world was scored in full).
        status: ``scored`` (oracle-Psi DVH too), ``pruned`` (its bound cannot beat the best
            score) or ``over_budget`` (not scored: ``--dvh_worlds`` was spent).
    """

    stage: str
    world: CandidateWorld
    radius: float
    summary: CandidateSummary
    status: str

    @property
    def id(self) -> str:
        return candidate_id(self.world, self.radius)

    @property
    def rank_key(self) -> tuple[bool, float]:
        """Scored candidates first by score, then the others by bound."""
        s = self.summary
        return (s.score is None, s.score if s.score is not None else s.bound)

    def to_json(self) -> dict[str, Any]:
        return {"id": self.id, "stage": self.stage, "label": self.world.label,
                "world": self.world.to_json(), "radius": self.radius,
                "scenario_name": BASE_SCENARIO,
                "scenario_text": self.world.scenario_text(self.radius),
                "status": self.status, "summary": self.summary.to_json()}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> CandidateResult:
        return cls(str(data["stage"]), CandidateWorld.from_json(data["world"]),
                   float(data["radius"]), CandidateSummary.from_json(data["summary"]),
                   str(data["status"]))

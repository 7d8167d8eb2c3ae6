"""The world-calibration procedure (:func:`calibrate`) and its FCN rerun (:func:`rerun_fcn`),
resumable through a :class:`~grop_drake.evaluation.store.ResultStore` (the model:
:mod:`~.candidates`).

Sequential, coarse to fine. Screens A then B run PETLON only (cheap: it never reads Psi), every
world at every reach radius; after each screen the best PETLON match (smallest bound) seeds
the next. Then worlds are taken in order of their bound and scored in full -- region ground
truth (the expensive part), oracle-Psi DVH, PETLON -- until ``dvh_worlds`` are done or the
next bound cannot beat the best score (:func:`~.candidates.branch_and_bound`: a skipped
world provably loses). Everything is a function of the stored records, so an interrupted run
resumes to the same result.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grop_drake.evaluation.disjoint import check_eval_train_disjoint
from grop_drake.evaluation.run import ExecutorSettings, run_units
from grop_drake.evaluation.store import ResultStore
from grop_drake.evaluation.tasks import TaskSpec, make_tasks
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.studies.calibration.candidates import (
    BASE_SCENARIO,
    BASELINE_WORLD,
    CALIB_ENV_TAG,
    DEFAULT_RADII,
    INCUMBENT,
    MIN_ROOT_SEED,
    PAPER_TARGETS,
    STAGES,
    STUDY,
    CalibrationError,
    CandidateResult,
    CandidateSummary,
    CandidateWorld,
    Decision,
    Selection,
    branch_and_bound,
    calibration_environment_seed,
    decide,
    stage_worlds,
    summarize_candidate,
)
from grop_drake.studies.calibration.oracle import (
    CalibrationRecord,
    CalibrationUnit,
    record_key,
    run_calibration_unit,
)
from grop_drake.world.scenario_io import LoadScenario, dump_scenario, scenario_fingerprint

__all__ = ["CalibrationResult", "CalibrationRun", "CalibrationSettings", "FcnRerun",
           "calibrate", "rerun_fcn"]


@dataclass(frozen=True)
class CalibrationSettings:
    """What the calibration measures (``identity`` must match for a resume, except
    ``radii``, ``dvh_worlds`` and ``stages``: records are keyed by radius, and a rerun with a
    larger budget or a further stage continues the same records).

    Raises:
        CalibrationError: a setting out of range.
    """

    seed: int = MIN_ROOT_SEED
    num_envs: int = 15
    tasks_per_env: int = 8
    gt_trials: int = 3
    gt_cutoff: float = 1.2
    radii: tuple[float, ...] = DEFAULT_RADII
    velocity: float = 0.6
    dvh_worlds: int = 3
    stages: tuple[str, ...] = STAGES

    def __post_init__(self) -> None:
        object.__setattr__(self, "radii", tuple(float(r) for r in self.radii))
        object.__setattr__(self, "stages", tuple(self.stages))
        if self.seed < MIN_ROOT_SEED:
            raise CalibrationError(f"calibration root seeds are >= {MIN_ROOT_SEED} (their own "
                                   f"namespace), got {self.seed}")
        for name in ("num_envs", "tasks_per_env", "gt_trials"):
            if getattr(self, name) < 1:
                raise CalibrationError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.dvh_worlds < 0:
            raise CalibrationError(f"dvh_worlds must be >= 0, got {self.dvh_worlds}")
        if not self.gt_cutoff > 0 or not self.velocity > 0:
            raise CalibrationError("gt_cutoff and velocity must be > 0")
        if not self.radii or len(set(self.radii)) != len(self.radii) or \
                not all(0.1 <= r <= 5.0 for r in self.radii):
            raise CalibrationError(f"radii must be distinct numbers in [0.1, 5] m, got "
                                   f"{list(self.radii)}")
        if self.stages != STAGES[:len(self.stages)] or not self.stages:
            raise CalibrationError(f"stages run in order from A ({', '.join(STAGES)}), got "
                                   f"{list(self.stages)}")

    @property
    def num_tasks(self) -> int:
        return self.num_envs * self.tasks_per_env

    def identity(self) -> dict[str, Any]:
        base = BASELINE_WORLD.scenario()
        return {"experiment": STUDY, "seed": int(self.seed), "num_envs": int(self.num_envs),
                "tasks_per_env": int(self.tasks_per_env), "gt_trials": int(self.gt_trials),
                "gt_cutoff": float(self.gt_cutoff), "velocity": float(self.velocity),
                "base_scenario": BASE_SCENARIO,
                "base_scenario_sha256": scenario_fingerprint(base)}

    def to_json(self) -> dict[str, Any]:
        return {**self.identity(), "radii": list(self.radii), "dvh_worlds": self.dvh_worlds,
                "stages": list(self.stages)}


@dataclass(frozen=True)
class CalibrationResult:
    """The calibration's outcome (a function of the records only).

    Attributes:
        settings: The settings' JSON.
        candidates: Every candidate, in screening order (world, then radius).
        ranked: Candidate ids, scored ones by score first, then the others by bound.
        selection: What the branch and bound scored and skipped (the incumbent is scored
            in full in any case, after it).
        incumbent: The incumbent's candidate id (the shipped world at the shipped reach
            radius), or None if it is not among the candidates.
    """

    settings: dict[str, Any]
    candidates: tuple[CandidateResult, ...]
    ranked: tuple[str, ...]
    selection: Selection
    incumbent: str | None = None

    @property
    def best(self) -> CandidateResult | None:
        """The best scored candidate (None when no world was scored)."""
        top = self.candidate(self.ranked[0]) if self.ranked else None
        return top if top is not None and top.summary.score is not None else None

    def candidate(self, candidate_id: str) -> CandidateResult | None:
        return next((c for c in self.candidates if c.id == candidate_id), None)

    @property
    def decision(self) -> Decision:
        """Whether the best candidate replaces the incumbent (:func:`~.candidates.decide`)."""
        inc = self.candidate(self.incumbent) if self.incumbent is not None else None
        return decide(inc, self.best)

    def to_json(self) -> dict[str, Any]:
        best = self.best
        sel = self.selection
        return {"experiment": STUDY, "settings": self.settings,
                "paper_targets": dict(PAPER_TARGETS),
                "candidates": [c.to_json() for c in self.candidates],
                "ranked": list(self.ranked), "best": best.id if best else None,
                "scored_worlds": list(sel.scored), "pruned_worlds": list(sel.pruned),
                "over_budget_worlds": list(sel.over_budget),
                "best_score": sel.best_score if sel.scored else None,
                "decision": self.decision.to_json()}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> CalibrationResult:
        sel = Selection(tuple(data["scored_worlds"]), tuple(data["pruned_worlds"]),
                        tuple(data["over_budget_worlds"]),
                        data["best_score"] if data["best_score"] is not None else float("inf"))
        return cls(data["settings"], tuple(CandidateResult.from_json(c)
                                           for c in data["candidates"]),
                   tuple(data["ranked"]), sel, data["decision"]["incumbent"])


@dataclass
class CalibrationRun:
    """A finished (or resumed) calibration: the result and what this invocation did."""

    result: CalibrationResult
    stage_wall_s: dict[str, float] = field(default_factory=dict)
    units: int = 0


class _Worlds:
    """The worlds screened so far (in order), their tasks, and their records in the store."""

    def __init__(self, settings: CalibrationSettings, store: ResultStore):
        self.settings = settings
        self.store = store
        self.stage: dict[str, str] = {}
        self.worlds: dict[str, CandidateWorld] = {}
        self._tasks: dict[str, tuple[str, list[TaskSpec]]] = {}

    def add(self, stage: str, world: CandidateWorld) -> None:
        if world.id not in self.worlds:
            self.stage[world.id], self.worlds[world.id] = stage, world

    def tasks(self, world: CandidateWorld) -> tuple[str, list[TaskSpec]]:
        """The world's scenario YAML and tasks (cached)."""
        if world.id not in self._tasks:
            s = self.settings
            scenario = world.scenario()
            self._tasks[world.id] = (dump_scenario(scenario), make_tasks(
                scenario, s.num_tasks, s.num_envs, s.seed, STUDY,
                env_seed=calibration_environment_seed))
        return self._tasks[world.id]

    def records(self, world: CandidateWorld, psi: str, radius: float
                ) -> list[CalibrationRecord] | None:
        """Every task's record of one kind (None if any is missing); for ``petlon`` a full
        record stands in for a missing screen record (its PETLON is the same), without DVH."""
        kinds = ("petlon", "oracle") if psi == "petlon" else (psi,)
        out = []
        for t in self.tasks(world)[1]:
            data = next((d for k in kinds if (d := self.store.get(
                record_key(world.id, k, t.index, radius))) is not None), None)
            if data is None:
                return None
            rec = CalibrationRecord.from_json(data)
            out.append(rec if psi != "petlon" else
                       CalibrationRecord(rec.task, rec.env_index, rec.radius, "petlon",
                                         rec.petlon, None, {}, rec.unit_s, 0.0))
        return out

    def units(self, world: CandidateWorld, psi: str, radii: Sequence[float]
              ) -> list[CalibrationUnit]:
        """One unit per task with a record of this kind missing at some radius."""
        yaml, tasks = self.tasks(world)
        s = self.settings
        kinds = ("petlon", "oracle") if psi == "petlon" else (psi,)
        return [CalibrationUnit(world.id, yaml, t, tuple(radii), s.velocity, psi,
                                s.gt_trials, s.gt_cutoff)
                for t in tasks if any(all(record_key(world.id, k, t.index, r) not in self.store
                                          for k in kinds) for r in radii)]

    def summary(self, world: CandidateWorld, radius: float) -> CandidateSummary:
        recs = self.records(world, "oracle", radius) or self.records(world, "petlon", radius)
        if recs is None:
            raise CalibrationError(f"world {world.label}: records missing at r={radius}")
        return summarize_candidate(recs)


def _run(store: ResultStore, units: list[CalibrationUnit], executor: ExecutorSettings,
         desc: str) -> float:
    units = sorted(units, key=lambda u: (u.world_id, u.task.env_index, u.task.index))
    return run_units(store, units, executor, desc, fn=run_calibration_unit)


def calibrate(settings: CalibrationSettings, store: ResultStore, executor: ExecutorSettings,
              log: Callable[[str], None] = lambda line: None) -> CalibrationRun:
    """Runs (or resumes) the procedure of the module docstring into the open ``store``."""
    worlds = _Worlds(settings, store)
    radii = settings.radii
    walls: dict[str, float] = {}
    computed = 0
    best: CandidateWorld | None = None
    for stage in settings.stages:
        for w in stage_worlds(stage, best):
            worlds.add(stage, w)
        units = [u for w in worlds.worlds.values() for u in worlds.units(w, "petlon", radii)]
        walls[f"screen {stage}"] = round(_run(store, units, executor, f"screen {stage}"), 1)
        computed += len(units)
        rows = [(w, r, worlds.summary(w, r)) for w in worlds.worlds.values() for r in radii]
        best, r, s = min(rows, key=lambda row: row[2].bound)
        log(f"after screen {stage}: best PETLON match {best.label} r={r:.2f} PETLON "
            f"{s.petlon.mean:.3f} (bound {s.bound:.3f})")
    # The incumbent (the shipped default world) is always screened, after the stages: the
    # stages are a greedy path (B varies A's best), so without it a rerun could pick a world
    # without ever measuring the one it replaces on the same seeds.
    incumbent = CandidateWorld.from_scenario(LoadScenario())
    if incumbent.id not in worlds.worlds:
        worlds.add(INCUMBENT, incumbent)
        units = worlds.units(incumbent, "petlon", radii)
        walls[f"screen {INCUMBENT}"] = round(_run(store, units, executor, INCUMBENT), 1)
        computed += len(units)
        s = min((worlds.summary(incumbent, r) for r in radii), key=lambda x: x.bound)
        log(f"incumbent {incumbent.label}: PETLON {s.petlon.mean:.3f} (bound {s.bound:.3f})")
    bounds = {wid: min(worlds.summary(w, r).bound for r in radii)
              for wid, w in worlds.worlds.items()}
    start = time.perf_counter()

    def score(wid: str) -> float:
        nonlocal computed
        w = worlds.worlds[wid]
        units = worlds.units(w, "oracle", radii)
        _run(store, units, executor, f"DVH {wid}")
        computed += len(units)
        best_score = min(summarize_candidate(worlds.records(w, "oracle", r)).score
                         for r in radii)
        log(f"scored {w.label}: {best_score:.3f}")
        return best_score

    selection = branch_and_bound(bounds, score, settings.dvh_worlds)
    if incumbent.id not in selection.scored:
        # The decision compares full scores: the incumbent is scored whatever its bound.
        inc_score = score(incumbent.id)
        selection = Selection((*selection.scored, incumbent.id),
                              tuple(w for w in selection.pruned if w != incumbent.id),
                              tuple(w for w in selection.over_budget if w != incumbent.id),
                              min(selection.best_score, inc_score))
    walls["DVH"] = round(time.perf_counter() - start, 1)
    status = {**dict.fromkeys(selection.scored, "scored"),
              **dict.fromkeys(selection.pruned, "pruned"),
              **dict.fromkeys(selection.over_budget, "over_budget")}
    candidates = []
    for wid, w in worlds.worlds.items():
        for r in radii:
            summary = (summarize_candidate(worlds.records(w, "oracle", r))
                       if status[wid] == "scored" else worlds.summary(w, r))
            if status[wid] != "scored":
                summary = CandidateSummary(summary.petlon, summary.bound)
            candidates.append(CandidateResult(worlds.stage[wid], w, r, summary, status[wid]))
    ranked = tuple(c.id for c in sorted(candidates, key=lambda c: c.rank_key))
    shipped_radius = LoadScenario().baselines.reach_radius
    inc = next((c.id for c in candidates if c.world == incumbent
                and math.isclose(c.radius, shipped_radius)), None)
    result = CalibrationResult(settings.to_json(), tuple(candidates), ranked, selection, inc)
    return CalibrationRun(result, walls, computed)


# ------------------------------------------------------------------------------ FCN rerun
@dataclass(frozen=True)
class FcnRerun:
    """One candidate replanned with a trained FCN as DVH's Psi, against its oracle run."""

    candidate: CandidateResult
    checkpoint: dict[str, Any]
    disjointness: dict[str, Any]
    fcn: CandidateSummary
    oracle: CandidateSummary
    petlon_identical: bool
    side_fea_mae_vs_oracle: float | None
    dvh_same_sides_as_oracle: float

    def to_json(self) -> dict[str, Any]:
        return {"candidate": self.candidate.id, "label": self.candidate.world.label,
                "radius": self.candidate.radius, "checkpoint": self.checkpoint,
                "disjointness": self.disjointness, "fcn": self.fcn.to_json(),
                "oracle": self.oracle.to_json(), "petlon_identical": self.petlon_identical,
                "side_fea_mae_vs_oracle": self.side_fea_mae_vs_oracle,
                "dvh_same_sides_as_oracle": self.dvh_same_sides_as_oracle}


def _petlon_view(rec: CalibrationRecord) -> dict:
    data = rec.petlon.to_json()
    data.pop("planning_s")  # wall time
    return data


def rerun_fcn(settings: CalibrationSettings, oracle_store: ResultStore, fcn_store: ResultStore,
              candidate: CandidateResult, checkpoint: CheckpointRef, executor: ExecutorSettings,
              train_data: str | None = None) -> tuple[FcnRerun, int]:
    """Replans ``candidate``'s tasks with ``checkpoint`` as DVH's Psi (into ``fcn_store``)
    and compares with its oracle-Psi records (in ``oracle_store``); PETLON must come out
    identical (it never reads Psi).

    Returns:
        The comparison and the number of units computed.

    Raises:
        CalibrationError: the candidate was not scored with oracle Psi.
        StudyError: calibration environments that are training environments.
    """
    world, radius = candidate.world, candidate.radius
    oracle_worlds = _Worlds(settings, oracle_store)
    oracle = oracle_worlds.records(world, "oracle", radius)
    if oracle is None:
        raise CalibrationError(f"candidate {candidate.id} has no oracle-Psi DVH records (it "
                               f"was {candidate.status}); rerun only scored candidates")
    yaml, tasks = oracle_worlds.tasks(world)
    disjoint = {**check_eval_train_disjoint(checkpoint, {t.env_seed for t in tasks}, train_data),
                "namespace": f"calibration environments: SeedSequence(({CALIB_ENV_TAG:#x}, seed, "
                             f"e)); training (collect.py): SeedSequence((0xe7a1, seed, e))"}
    units = [CalibrationUnit(world.id, yaml, t, (radius,), settings.velocity, "fcn",
                             checkpoint=checkpoint) for t in tasks
             if record_key(world.id, "fcn", t.index, radius) not in fcn_store]
    _run(fcn_store, units, executor, f"FCN {candidate.id}")
    fcn = _Worlds(settings, fcn_store).records(world, "fcn", radius)
    pairs = list(zip(fcn, oracle, strict=True))
    errs = [abs(a.side_fea[t][s] - b.side_fea[t][s]) for a, b in pairs for t in a.side_fea
            for s in a.side_fea[t] if a.side_fea[t][s] is not None
            and b.side_fea[t][s] is not None]
    ck = checkpoint.info()
    return FcnRerun(
        candidate, {k: ck.get(k) for k in ("path", "sha256")}, disjoint,
        summarize_candidate(fcn), summarize_candidate(oracle),
        all(_petlon_view(a) == _petlon_view(b) for a, b in pairs),
        float(np.mean(errs)) if errs else None,
        float(np.mean([a.dvh.sides == b.dvh.sides for a, b in pairs]))), len(units)

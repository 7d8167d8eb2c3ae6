"""Where GROP's advantage lives: the GROP variants against the baselines across world settings.

A sensitivity study varies one scenario parameter at a time (an :class:`Axis` of
:class:`Setting` s) and, in every setting, runs the same methods on that setting's tasks:

* ``noise``: the landing noise ``noise.sigma_xy`` (0.05 / 0.10 / 0.15 m). Psi is learned from
  trials under one landing noise, so the FCN should be retrained per sigma: a setting may carry
  its own checkpoint (``noise_axis(checkpoints=...)``); without one it uses the study's, which is
  then mis-specified at the other sigmas (the shipped ``fcn_small.pt`` was trained in the
  calibrated world, sigma_xy = 0.05 m, BUILD-notes.md);
* ``chairs``: the chair density ``environment.min_chairs``-``max_chairs`` (low 1-5, the
  calibrated 3-10, high 6-14). The default table has 18 seat slots
  (:func:`grop_drake.world.scene.seat_slot_count`: 8 per long side at 0.6 m pitch on the 4.8 m
  table, plus both ends); "high" stops at 14 so that every environment leaves at least 4
  slots free, and a range past the slot count is refused (``make_environment`` would clip it
  silently);
* ``reach``: the baselines' "close" radius ``baselines.reach_radius`` (0.65 / 0.85 / 1.05 m).
  Only the RandomCloseGoals baselines read it; GROP's records are identical across it.

Seeds and pairing. Every setting builds its tasks with
:func:`~grop_drake.evaluation.tasks.make_tasks` from the same study name and root seed, so task
``k`` has the same planning and execution seeds in every setting, and the same targets (they
depend on the table, not on the chairs); the landing noise draws the same standard normals,
scaled by the setting's sigma (common random numbers). Along ``noise`` and ``reach`` the
environments are identical too; along ``chairs`` they are redrawn from the same environment
seeds with the setting's chair counts. Within a setting every method sees the same tasks and
noise, so method differences are paired (paired t interval,
:func:`~grop_drake.evaluation.stats.paired_difference`); differences *between* settings are not
paired along ``chairs``.

Records. One :class:`~grop_drake.evaluation.store.ResultStore`; a run's record key is
``run/<task>/<method>@<id>`` where ``<id>`` is the first 12 hex digits of the sha256 of the
setting's scenario *as the method reads it*, plus ``+`` and the checkpoint's for the methods
that use the FCN. A method reads ``baselines`` only if its goals are the scenario's
RandomCloseGoals (:func:`reads_baselines`); for the others that section is fingerprinted at its
defaults. Settings with the same effective configuration (the calibrated world appears on all
three axes) therefore share their records, GROP is computed once for all reach settings,
methods that do not read Psi are not rerun per checkpoint, and ``--resume`` (also with more
axes, settings, methods or tasks) computes only what is missing.

The best baseline of a setting is the one with the highest mean completion in that setting,
chosen after the fact on the same tasks. Picking the maximum of several noisy means favours
the baseline side: the chosen mean is biased upwards (the winner's curse), so "GROP minus best
baseline" is biased downwards. Its interval is conservative for a claim that GROP's advantage
holds, and slightly liberal for a claim that it vanishes or reverses. No correction is made for
the number of settings compared. The results (``results.json``) are made from the records by
:mod:`~.sensitivity_results`.

No-learning rivals ("does the learning pay?"). Besides the GROP variants and the
baselines, ``methods`` may hold the rivals flagged :attr:`~grop_drake.evaluation.methods.Method.
no_learning` (:func:`split_methods`' third group): GROP-IRM (the inverse-reachability Psi) and
PETLON-standoff (uniform Psi, standoff goals). They run in every setting like the others, each
with the Psi :func:`~grop_drake.evaluation.methods.select_psi` gives it; neither reads
``baselines`` (their records are shared across the reach settings, like GROP's). The IRM's map
depends on neither the noise nor the chairs (:func:`~grop_drake.planning.reachability.map_key`),
so its lattice nodes are shared by every setting (and, with ``--cache_dir``, by every run). The
results add, per setting, each variant minus the best rival (the same paired interval and the
same after-the-fact choice of the best, which favours the rival's side).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from grop_drake.evaluation.disjoint import check_eval_train_disjoint
from grop_drake.evaluation.methods import Psi, get_method
from grop_drake.evaluation.run import RunSpec, TaskUnit, run_key, run_units
from grop_drake.evaluation.store import ResultStore
from grop_drake.evaluation.study import StudyPlan, StudyRun, StudySetup, open_store
from grop_drake.evaluation.tasks import TaskSpec, make_tasks
from grop_drake.learning.checkpoint import CheckpointError, CheckpointRef
from grop_drake.planning.config import RandomCloseGoals
from grop_drake.trials.judge import KINEMATIC, Judge
from grop_drake.trials.trial import check_scenario_world
from grop_drake.world.scenario import BaselineParams, Scenario, ScenarioError
from grop_drake.world.scenario_io import dump_scenario, scenario_fingerprint, with_overrides
from grop_drake.world.scene import seat_slot_count

__all__ = ["AXIS_NAMES", "CHAIR_NAMES", "CHAIR_RANGES", "NOISE_SIGMAS", "REACH_RADII", "Axis",
           "Condition", "MethodGroups", "SensitivityPlan", "Setting", "chairs_axis",
           "make_axes", "noise_axis", "pending_condition_units", "plan_sensitivity",
           "reach_axis", "reads_baselines", "resolve_axes", "run_sensitivity", "split_methods"]

#: The axes, in report order.
AXIS_NAMES = ("noise", "chairs", "reach")
#: Default settings of each axis (the middle one is the calibrated ``banquet`` world).
NOISE_SIGMAS = (0.05, 0.10, 0.15)
CHAIR_RANGES = ((1, 5), (3, 10), (6, 14))
CHAIR_NAMES = ("low", "calibrated", "high")
REACH_RADII = (0.65, 0.85, 1.05)


# ------------------------------------------------------------------------------ axes
@dataclass(frozen=True)
class Setting:
    """One value of an axis.

    Attributes:
        label: Display name (``0.10``, ``high 6-14``); unique within its axis.
        overrides: Scenario overrides layered on the study's scenario
            (``{"noise": {"sigma_xy": 0.1}}``,
            :func:`~grop_drake.world.scenario_io.with_overrides`).
        checkpoint: The FCN checkpoint of this setting (None: the study's ``--checkpoint``).
    """

    label: str
    overrides: Mapping[str, Any]
    checkpoint: str | Path | None = None


@dataclass(frozen=True)
class Axis:
    """A scenario parameter varied over settings, one at a time.

    Attributes:
        name: ``noise``, ``chairs``, ``reach`` (or your own).
        title: The figure's axis label.
        parameter: The scenario field(s) it sets.
        settings: Its settings, in plotting order.
        note: What a reader should know (e.g. who reads the parameter).
    """

    name: str
    title: str
    parameter: str
    settings: tuple[Setting, ...]
    note: str = ""

    def __post_init__(self) -> None:
        labels = [s.label for s in self.settings]
        if not labels:
            raise ValueError(f"axis {self.name!r} has no settings")
        if len(set(labels)) != len(labels):
            raise ValueError(f"axis {self.name!r}: setting labels must be unique, got {labels}")


def _metres(value: float) -> str:
    """A length label: two decimals (``0.10``), more where they matter (``0.125``)."""
    return f"{value:.2f}" if round(value, 2) == value else f"{value:g}"


def noise_axis(sigmas: Sequence[float] = NOISE_SIGMAS,
               checkpoints: Sequence[str | Path] | None = None) -> Axis:
    """Landing noise ``noise.sigma_xy`` (m), optionally with one checkpoint per sigma."""
    if checkpoints is not None and len(checkpoints) != len(sigmas):
        raise ValueError(f"need one checkpoint per sigma ({len(sigmas)}), got "
                         f"{len(checkpoints)}")
    ckpts = list(checkpoints) if checkpoints is not None else [None] * len(sigmas)
    return Axis("noise", "landing noise sigma_xy (m)", "noise.sigma_xy", tuple(
        Setting(_metres(s), {"noise": {"sigma_xy": float(s)}}, c)
        for s, c in zip(sigmas, ckpts, strict=True)),
        note="Psi is learned under one landing noise: "
             + ("one checkpoint per sigma." if checkpoints is not None else
                "the study's checkpoint for every sigma (mis-specified at the sigmas it was "
                "not trained on)."))


def chairs_axis(ranges: Sequence[tuple[int, int]] = CHAIR_RANGES,
                names: Sequence[str] | None = CHAIR_NAMES) -> Axis:
    """Chair density: chairs per environment drawn from ``[min, max]``."""
    if names is not None and len(names) != len(ranges):
        names = None
    return Axis("chairs", "chairs per environment", "environment.min_chairs/max_chairs", tuple(
        Setting(f"{names[i]} {lo}-{hi}" if names else f"{lo}-{hi}",
                {"environment": {"min_chairs": int(lo), "max_chairs": int(hi)}})
        for i, (lo, hi) in enumerate(ranges)),
        note="environments redrawn from the same seeds with the setting's chair counts (the "
             "targets stay the same)")


def reach_axis(radii: Sequence[float] = REACH_RADII) -> Axis:
    """The baselines' "close" radius ``baselines.reach_radius`` (m)."""
    return Axis("reach", "baselines' reach radius (m)", "baselines.reach_radius", tuple(
        Setting(_metres(r), {"baselines": {"reach_radius": float(r)}}) for r in radii),
        note="only the baselines' random close goals read it; GROP's records are the same "
             "in every setting")


def make_axes(names: Sequence[str] = AXIS_NAMES, *, noise_sigmas: Sequence[float] = NOISE_SIGMAS,
              noise_checkpoints: Sequence[str | Path] | None = None,
              chair_ranges: Sequence[tuple[int, int]] | None = None,
              reach_radii: Sequence[float] = REACH_RADII) -> list[Axis]:
    """The named axes (``chair_ranges=None``: the default low / calibrated / high).

    Raises:
        KeyError: an unknown axis name (the message lists the known ones).
    """
    out = []
    for name in names:
        if name == "noise":
            out.append(noise_axis(noise_sigmas, noise_checkpoints))
        elif name == "chairs":
            out.append(chairs_axis() if chair_ranges is None else chairs_axis(chair_ranges, None))
        elif name == "reach":
            out.append(reach_axis(reach_radii))
        else:
            raise KeyError(f"unknown axis {name!r}; known: {', '.join(AXIS_NAMES)}")
    return out


# ------------------------------------------------------------------------------ resolving
@dataclass(frozen=True)
class Condition:
    """A setting resolved against the study: its scenario, Psi and tasks.

    Attributes:
        axis: The axis name.
        label: The setting's label.
        overrides: The setting's scenario overrides.
        scenario_yaml: ``dump_scenario`` of the effective scenario (sent to workers).
        scenario_sha256: Its fingerprint.
        planner_sha256: The fingerprint with ``baselines`` at its defaults: the scenario as
            the methods that do not read it see it (:func:`reads_baselines`).
        checkpoint: Psi (the setting's own checkpoint or the study's).
        own_checkpoint: Whether the checkpoint is the setting's own (not the study's).
        tasks: The setting's tasks.
        base: The effective configuration is the study's own scenario and checkpoint.
        velocity: The scenario's base speed (m/s): the runs' velocity.
    """

    axis: str
    label: str
    overrides: Mapping[str, Any]
    scenario_yaml: str
    scenario_sha256: str
    planner_sha256: str
    checkpoint: CheckpointRef | None
    own_checkpoint: bool
    tasks: tuple[TaskSpec, ...]
    base: bool
    velocity: float

    def run_label(self, method: str) -> str:
        """The record label of ``method`` in this setting (see the module docstring)."""
        sha = self.scenario_sha256 if reads_baselines(method) else self.planner_sha256
        label = f"{method}@{sha[:12]}"
        if get_method(method).uses_fcn and self.checkpoint is not None:
            label += f"+{self.checkpoint.sha256[:12]}"
        return label

    def chair_counts(self) -> list[int]:
        """Chairs of each of the setting's environments (by environment index)."""
        envs = {t.env_index: t.environment_json for t in self.tasks}
        return [len(json.loads(envs[e])["chairs"]) for e in sorted(envs)]


def resolve_axes(axes: Sequence[Axis], scenario: Scenario, checkpoint: CheckpointRef | None,
                 num_tasks: int, num_envs: int, seed: int, study: str) -> list[Condition]:
    """Every setting of every axis as a :class:`Condition`, validated before anything runs.

    Each setting's scenario is checked (values, and its world:
    :func:`grop_drake.trials.trial.check_scenario_world`), its chair range against the table's seat
    slots, and its checkpoint against the scenario's image geometry.

    Raises:
        ScenarioError, CheckpointError, TaskError: naming the axis and setting.
    """

    base_sha = scenario_fingerprint(scenario)
    tasks_memo: dict[str, tuple[TaskSpec, ...]] = {}
    out = []
    for axis in axes:
        for s in axis.settings:
            where = f"axis {axis.name!r}, setting {s.label!r}"
            sc = with_overrides(scenario, s.overrides, where=where)
            sha = scenario_fingerprint(sc)
            if sha not in tasks_memo:
                try:
                    check_scenario_world(sc)
                except ScenarioError as e:
                    raise ScenarioError(f"{where}: {e}") from e
                slots = seat_slot_count(sc)
                if sc.environment.max_chairs > slots:
                    raise ScenarioError(f"{where}: environment.max_chairs "
                                        f"{sc.environment.max_chairs} exceeds the table's "
                                        f"{slots} seat slots")
                tasks_memo[sha] = tuple(make_tasks(sc, num_tasks, num_envs, seed, study))
            ck = checkpoint
            if s.checkpoint is not None:
                try:
                    ck = CheckpointRef.from_path(s.checkpoint)
                except CheckpointError as e:
                    raise CheckpointError(f"{where}: {e}") from e
            if ck is not None:
                try:
                    ck.load_for(sc)
                except CheckpointError as e:
                    raise CheckpointError(f"{where}: {e}") from e
            same_ck = (ck is None and checkpoint is None) or (
                ck is not None and checkpoint is not None and ck.sha256 == checkpoint.sha256)
            planner_sha = scenario_fingerprint(dataclasses.replace(sc, baselines=BaselineParams()))
            out.append(Condition(axis.name, s.label, s.overrides, dump_scenario(sc), sha,
                                 planner_sha, ck,
                                 s.checkpoint is not None, tasks_memo[sha],
                                 sha == base_sha and same_ck, float(sc.navigation.velocity)))
    return out


def reads_baselines(method: str) -> bool:
    """Whether ``method`` reads the scenario's ``baselines`` (its goals are RandomCloseGoals
    with the scenario's reach radius)."""
    goals = get_method(method).planner.goals
    return isinstance(goals, RandomCloseGoals) and goals.reach_radius is None


@dataclass(frozen=True)
class MethodGroups:
    """The methods of a sensitivity study by role (each in the order given).

    Attributes:
        variants: The GROP variants (each is compared with the baselines and the rivals).
        baselines: The paper's baselines.
        no_learning: The no-learning rivals (:attr:`~grop_drake.evaluation.methods.Method.
            no_learning`: GROP-IRM, PETLON-standoff); may be empty.
    """

    variants: tuple[str, ...]
    baselines: tuple[str, ...]
    no_learning: tuple[str, ...] = ()


def split_methods(methods: Sequence[str]) -> MethodGroups:
    """The GROP variants, baselines and no-learning rivals among ``methods``.

    Raises:
        ValueError: no variant, no baseline, a duplicate, an oracle method (this study has
            no ground truth), or a method that is none of the three.
    """
    if len(set(methods)) != len(methods):
        raise ValueError(f"a method is listed twice: {', '.join(methods)}")
    variants = tuple(m for m in methods if get_method(m).grop_variant)
    baselines = tuple(m for m in methods if get_method(m).baseline)
    rivals = tuple(m for m in methods if get_method(m).no_learning)
    oracle = [m for m in methods if get_method(m).psi is Psi.ORACLE]
    if oracle:
        raise ValueError(f"{', '.join(oracle)} plans with ground-truth heatmaps, which this "
                         f"study does not compute")
    other = [m for m in methods if m not in (*variants, *baselines, *rivals)]
    if other:
        raise ValueError(f"{', '.join(other)} is neither a GROP variant, a baseline nor a "
                         f"no-learning rival")
    if not variants or not baselines:
        raise ValueError(f"need at least one GROP variant and one baseline, got "
                         f"{', '.join(methods)}")
    return MethodGroups(variants, baselines, rivals)


@dataclass(frozen=True)
class SensitivityPlan(StudyPlan):
    """A :class:`~grop_drake.evaluation.study.StudyPlan` whose tasks and runs are per setting.

    Attributes:
        axes: The axes.
        conditions: Every setting of every axis, resolved (axis order, then setting order).
        methods: The methods run in every setting.
        R: The success bonus of every run.
    """

    axes: tuple[Axis, ...] = ()
    conditions: tuple[Condition, ...] = ()
    methods: tuple[str, ...] = ()
    R: float = field(kw_only=True)

    def run_specs(self, condition: Condition) -> list[RunSpec]:
        """The runs of ``condition`` (their labels are the setting's record labels)."""
        return [RunSpec.with_success_bonus(m, condition.velocity, self.R,
                                           condition.run_label(m))
                for m in self.methods]


def plan_sensitivity(setup: StudySetup, axes: Sequence[Axis], methods: Sequence[str],
                     num_tasks: int, num_envs: int, *, R: float,
                     name: str = "sensitivity") -> SensitivityPlan:
    """Resolves the axes against the study's scenario and checkpoint (nothing is written).

    Raises:
        ValueError: bad methods (:func:`split_methods`).
        ScenarioError, CheckpointError, TaskError: a setting that cannot run.
    """
    split_methods(methods)
    conditions = resolve_axes(axes, setup.scenario, setup.checkpoint, num_tasks, num_envs,
                              setup.seed, name)
    return SensitivityPlan(name, [], [], {"num_envs": int(num_envs), "R": float(R)},
                           axes=tuple(axes), conditions=tuple(conditions),
                           methods=tuple(methods), R=float(R))


# ------------------------------------------------------------------------------ running
def pending_condition_units(store: ResultStore, plan: SensitivityPlan,
                            cache_dir: Path | None = None, judge: Judge = KINEMATIC
                            ) -> list[TaskUnit]:
    """One unit per (distinct configuration, task) with something missing; each record is
    scheduled once even where settings share it. Sorted by scenario, then environment.
    ``cache_dir``, ``judge``: the units' :attr:`~grop_drake.evaluation.run.TaskUnit.cache_dir`
    and :attr:`~grop_drake.evaluation.run.TaskUnit.judge`."""
    scheduled: set[str] = set()
    order: dict[str, int] = {}
    units = []
    for c in plan.conditions:
        order.setdefault(c.scenario_sha256, len(order))
        specs = plan.run_specs(c)
        for task in c.tasks:
            todo = []
            for spec in specs:
                key = run_key(task.index, spec.key)
                if key not in store and key not in scheduled:
                    scheduled.add(key)
                    todo.append(spec)
            if todo:
                units.append(TaskUnit(c.scenario_yaml, c.checkpoint, task, tuple(todo),
                                      cache_dir=cache_dir, judge=judge))
    units.sort(key=lambda u: (order[_sha(u.scenario_yaml)], u.task.env_index, u.task.index))
    return units


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def run_sensitivity(setup: StudySetup, plan: SensitivityPlan) -> StudyRun:
    """Checks disjointness per checkpoint, claims the folder, computes the missing records.

    The study's checkpoint is checked against ``--train_data`` when given; a setting's own
    checkpoint against its recorded split (the fallback of
    :func:`~grop_drake.evaluation.disjoint.check_eval_train_disjoint`).

    Raises:
        StudyError: overlapping training/evaluation environments, or an output folder that
            cannot be used (both before anything is written).
    """
    groups: dict[str, tuple[CheckpointRef | None, set[int]]] = {}
    for c in plan.conditions:
        sha = c.checkpoint.sha256 if c.checkpoint is not None else ""
        groups.setdefault(sha, (c.checkpoint, set()))[1].update(t.env_seed for t in c.tasks)
    per = {}
    study_sha = setup.checkpoint.sha256 if setup.checkpoint is not None else ""
    for sha, (ck, seeds) in groups.items():
        per[sha[:12] or "none"] = check_eval_train_disjoint(
            ck, seeds, setup.train_data if sha == study_sha else None)
    disjoint = {"disjoint": all(d["disjoint"] for d in per.values()),
                "method": "; ".join(f"checkpoint {k}: {d['method']}" for k, d in per.items()),
                "eval_seeds": len({s for _, seeds in groups.values() for s in seeds}),
                "namespace": next(iter(per.values()))["namespace"],
                "per_checkpoint": per}
    store = open_store(setup, plan)  # held until the caller closes the run
    try:
        units = pending_condition_units(store, plan, setup.cache_dir, setup.judge)
        wall = run_units(store, units, setup.executor, plan.name)
    except BaseException:
        store.close()
        raise
    return StudyRun(setup, plan, store, disjoint, wall, len(units))

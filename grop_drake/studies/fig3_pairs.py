"""Methods of two Fig. 3 runs compared task by task, where the runs share tasks and draws.

Two ``fig3_methods`` runs with the same seed, environments and world (up to fields that change
no task, such as the rivals' ``baselines``) plan and execute the same tasks with the same
landing draws, whatever checkpoint each was given. :func:`pair_runs` checks that -- every
task's ground truth (``area_m2`` and ``gt_fea`` of its difficulty record, which no Psi and no
rival enters) must be equal in both -- and gives, per pair of (run, method), the paired
difference of the completion rate (and, with the judge ``both``, of the kinematic judge's
completion on the same attempts) and of the execution time, with 95 % paired t intervals.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from grop_drake.evaluation.records import DifficultyRecord, RunRecord
from grop_drake.evaluation.stats import paired_difference
from grop_drake.evaluation.store import StudyError, read_records

__all__ = ["pair_runs"]


def _runs(directory: Path) -> tuple[dict[int, DifficultyRecord], dict[tuple[int, str],
                                                                      RunRecord]]:
    difficulty, runs = {}, {}
    for key, data in read_records(directory).items():
        kind, task, *label = key.split("/")
        if kind == "difficulty":
            difficulty[int(task)] = DifficultyRecord.from_json(data)
        elif kind == "run":
            runs[(int(task), "/".join(label))] = RunRecord.from_json(data)
    return difficulty, runs


def _kinematic(r: RunRecord) -> float:
    seats = r.kinematic_seats or {}
    return sum(seats.values()) / len(r.seats) if r.seats else 0.0


def pair_runs(pairs: Sequence[tuple[tuple[Path, str], tuple[Path, str]]]) -> dict:
    """``{"pairs": [...]}``: for each ``((run_a, method_a), (run_b, method_b))`` the paired
    differences ``a - b`` over the tasks both runs hold.

    Raises:
        StudyError: a run without the method, or two runs whose tasks differ.
    """
    cache: dict[Path, tuple] = {}
    out = []
    for (da, ma), (db, mb) in pairs:
        runs = []
        for d in (Path(da), Path(db)):
            if d not in cache:
                cache[d] = _runs(d)
            runs.append(cache[d])
        (diff_a, run_a), (diff_b, run_b) = runs
        tasks = sorted(set(diff_a) & set(diff_b))
        for t in tasks:
            a, b = diff_a[t], diff_b[t]
            if a.area_m2 != b.area_m2 or a.gt_fea != b.gt_fea:
                raise StudyError(f"{da} and {db} differ in task {t}'s ground truth: not the "
                                 f"same tasks and draws")
        missing = [f"{d}:{m}" for d, m, rs in ((da, ma, run_a), (db, mb, run_b))
                   if not all((t, m) in rs for t in tasks)]
        if missing or not tasks:
            raise StudyError(f"no paired records for {', '.join(missing) or 'these runs'}")
        ra, rb = [run_a[(t, ma)] for t in tasks], [run_b[(t, mb)] for t in tasks]
        entry = {"a": f"{da}:{ma}", "b": f"{db}:{mb}", "tasks": len(tasks),
                 "judges": sorted({r.judge for r in ra + rb}),
                 "completion_rate": paired_difference(ra, rb, lambda r: r.completion_rate),
                 "time_s": paired_difference(ra, rb, lambda r: r.time_s or 0.0)}
        if all(r.kinematic_seats is not None for r in ra + rb):
            entry["kinematic_completion_rate"] = paired_difference(ra, rb, _kinematic)
        out.append(entry)
    return {"experiment": "fig3_pairs", "pairs": out}

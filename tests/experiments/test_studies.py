"""Tiny versions of every paper experiment: outputs, resumability, seeds, and every aggregate
recomputed by hand from records.jsonl (their numbers are pinned in
tests/experiments/test_golden.py)."""

import json
import types

import numpy as np
import pytest

from experiments import (
    fig3_methods,
    fig4_illustrative,
    loading_demo,
    report,
    table1_velocity,
)
from grop_drake.evaluation.aggregate import GROUPS
from grop_drake.evaluation.context import Context
from grop_drake.evaluation.disjoint import check_eval_train_disjoint
from grop_drake.evaluation.methods import get_method
from grop_drake.evaluation.run import RunSpec, plan_and_execute, run_task
from grop_drake.evaluation.store import StudyError
from grop_drake.evaluation.tasks import eval_environment_seed, make_tasks
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.planning.config import PAPER_R
from grop_drake.world.robot import Q_CARRY
from grop_drake.world.ur5e_dh import V_MAX
from tests.helpers import FIG3_GOLDEN_METHODS, SCENARIO_TEXT
from tools.golden import read_records


@pytest.fixture(scope="module")
def checkpoint(tiny_checkpoint):
    """The shared tiny real checkpoint (tests/conftest.py), as a path string."""
    return str(tiny_checkpoint)


# ------------------------------------------------------------------------------- seeds
def test_eval_environments_are_not_training_environments():
    from grop_drake.dataset.collect import environment_seed

    train = {environment_seed(r, e) for r in range(20) for e in range(100)}
    evals = {eval_environment_seed(r, e) for r in range(20) for e in range(100)}
    assert not train & evals
    assert len(evals) == 2000


@pytest.mark.slow
def test_disjointness_check_reads_the_training_dataset(tmp_path, make_tiny_checkpoint):
    from grop_drake.dataset.collect import CollectParams, collect_dataset, environment_seed
    from grop_drake.dataset.store import manifest_digest
    from grop_drake.world.scenario_io import LoadScenario

    data = tmp_path / "ds"
    collect_dataset(data, LoadScenario(), CollectParams(2, 1, (2, 2), 1, 7))
    ckpt = CheckpointRef.from_path(make_tiny_checkpoint(tmp_path, manifest_digest(data)))
    ok = check_eval_train_disjoint(ckpt, [eval_environment_seed(7, e) for e in range(5)], data)
    assert ok["disjoint"] and "training dataset" in ok["method"] and "(root seed 7)" in ok["method"]
    with pytest.raises(StudyError, match="are training environments"):
        check_eval_train_disjoint(ckpt, [environment_seed(7, 1)], data)
    (tmp_path / "other").mkdir()
    other = CheckpointRef.from_path(make_tiny_checkpoint(tmp_path / "other", "0" * 64))
    with pytest.raises(StudyError, match="not the checkpoint's training data"):
        check_eval_train_disjoint(other, [1], data)


def test_disjointness_without_dataset_checks_the_seed_roots(checkpoint):
    from grop_drake.dataset.collect import environment_seed

    ref = CheckpointRef.from_path(checkpoint)
    ok = check_eval_train_disjoint(ref, [eval_environment_seed(0, 0)])
    assert ok["disjoint"] and "every root <" in ok["method"]
    with pytest.raises(StudyError):
        check_eval_train_disjoint(ref, [environment_seed(3, 4)])


def test_tasks_are_deterministic_and_paired(checkpoint):
    from grop_drake.world.scenario_io import LoadScenario

    sc = LoadScenario()
    a = make_tasks(sc, 4, 2, 0, "fig3")
    assert a == make_tasks(sc, 4, 2, 0, "fig3")
    assert [t.env_index for t in a] == [0, 1, 0, 1]
    assert a[0].targets != make_tasks(sc, 1, 2, 0, "table1")[0].targets
    for t in a:
        xy = np.array(t.targets)[:, :2]
        assert np.all(np.diff(xy[:, 0]) > 0)
        d = np.linalg.norm(xy[:, None] - xy[None], axis=-1)
        assert np.all(d[~np.eye(3, dtype=bool)] >= sc.targets.min_separation)
    assert len({t.exec_seed for t in a}) == 4 and a[0].exec_seed != a[0].plan_seed


# ------------------------------------------------------------- aggregates, recomputed by hand
GROUP_NAMES = ("easy", "normal", "hard")


def _mean(values):
    values = [v for v in values if v is not None]
    return sum(values) / len(values)


def _groups_by_hand(areas: dict[int, float]) -> dict[str, list[int]]:
    """The difficulty rule written out: sort by feasible area (descending, ties by task
    index) and split into thirds, the first ``n mod 3`` groups one task larger (the
    semantics of ``numpy.array_split``)."""
    order = sorted(areas, key=lambda k: (-areas[k], k))
    base, extra = divmod(len(order), 3)
    out, start = {}, 0
    for i, g in enumerate(GROUP_NAMES):
        size = base + (1 if i < extra else 0)
        out[g] = sorted(order[start:start + size])
        start += size
    return out


def test_groups_by_hand_follow_array_split():
    areas = {0: 1.0, 1: 3.0, 2: 3.0, 3: 0.5, 4: 2.0, 5: 0.0, 6: 2.5}
    # Order: 1 (3.0), 2 (3.0, tie -> index), 6, 4, 0, 3, 5; sizes 3, 2, 2.
    assert _groups_by_hand(areas) == {"easy": [1, 2, 6], "normal": [0, 4], "hard": [3, 5]}
    assert _groups_by_hand({0: 1.0, 1: 2.0, 2: 0.0}) == {"easy": [1], "normal": [0],
                                                        "hard": [2]}


def _summary_by_hand(records: list[dict]) -> dict:
    return {"tasks": len(records),
            "completion_rate": _mean([r["completion_rate"] for r in records]),
            "mean_time_s": _mean([r["time_s"] for r in records]),
            "seats_set": sum(r["seats_set"] for r in records),
            "seats": sum(len(r["seats"]) for r in records)}


def _assert_summary(actual: dict, expected: dict, where: str) -> None:
    # results.json rounds completion to 4 and time to 3 decimals.
    assert actual["tasks"] == expected["tasks"], where
    assert actual["seats_set"] == expected["seats_set"], where
    assert actual["seats"] == expected["seats"], where
    assert actual["completion_rate"] == pytest.approx(expected["completion_rate"], abs=5.1e-5), \
        where
    assert actual["mean_time_s"] == pytest.approx(expected["mean_time_s"], abs=5.1e-4), where


def test_fig3_aggregates_are_the_records_averaged_by_hand(fig3_run):
    out, _ = fig3_run
    res = json.loads((out / "results.json").read_text())
    records = read_records(out)
    tasks = sorted(int(k.split("/")[1]) for k in records if k.startswith("difficulty/"))
    assert tasks == [0, 1, 2]
    areas = {k: records[f"difficulty/{k}"]["area_m2"] for k in tasks}
    groups = _groups_by_hand(areas)
    for g, members in groups.items():
        info = res["groups"][g]
        assert info["tasks"] == len(members)
        assert info["area_m2_min"] == min(areas[k] for k in members)
        assert info["area_m2_max"] == max(areas[k] for k in members)
    for m in res["methods"]:
        for g, members in [*groups.items(), ("all", tasks)]:
            rs = [records[f"run/{k}/{m}"] for k in members]
            _assert_summary(res["by_method"][m][g], _summary_by_hand(rs), f"{m}/{g}")
            north = [s == "north" for r in rs for s in r["sides"].values()]
            assert north, f"{m}/{g}: no unload"
            assert res["by_method"][m][g]["north_fraction"] == pytest.approx(
                sum(north) / len(north), abs=5.1e-5)
        # Every record is consistent with itself: completion = seats set / seats.
        for k in tasks:
            r = records[f"run/{k}/{m}"]
            assert r["seats_set"] == sum(r["seats"].values())
            assert r["completion_rate"] == pytest.approx(r["seats_set"] / 3, abs=1e-6)
    # Paired differences over all tasks: the mean of the per-task differences.
    for m, entry in res["paired_vs_grop"].items():
        d = [records[f"run/{k}/grop"]["completion_rate"] - records[f"run/{k}/{m}"]
             ["completion_rate"] for k in tasks]
        assert entry["all"]["completion_rate"]["mean"] == pytest.approx(_mean(d), abs=5.1e-5)
        assert entry["all"]["completion_rate"]["n"] == 3


# --------------------------------------------------------------------------------- Fig. 3
def test_fig3_outputs_and_resume(fig3_run):
    out, argv = fig3_run
    for name in ("results.json", "results.md", "fig3_methods.png", "records.jsonl",
                 "config.json", "run_info.json"):
        assert (out / name).is_file(), name
    assert (out / "fig3_methods.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    res = json.loads((out / "results.json").read_text())
    assert res["methods"] == FIG3_GOLDEN_METHODS.split(",")
    assert [res["groups"][g]["tasks"] for g in GROUPS] == [1, 1, 1]
    assert res["settings"]["trials"] == 1 and res["tasks"] == {"count": 3, "envs": 2}
    assert res["disjointness"]["disjoint"] is True
    # One record per (task, method) and one difficulty record per task.
    records = (out / "records.jsonl").read_text().splitlines()
    assert len(records) == 3 * (len(res["methods"]) + 1)
    before = (out / "results.json").read_bytes()
    assert fig3_methods.main([*argv, "--resume"]) == 0
    assert (out / "results.json").read_bytes() == before
    assert len((out / "records.jsonl").read_text().splitlines()) == len(records)
    runs = json.loads((out / "run_info.json").read_text())["invocations"]
    assert runs[-1]["units_computed"] == 0
    md = (out / "results.md").read_text()
    assert "Wall time" in md and "disjoint = True" in md
    grop = res["by_method"]["grop"]["all"]
    assert f"{grop['completion_rate']:.3f} / {grop['mean_time_s']:.1f}" in md


def test_fig3_torn_record_is_recomputed_identically(fig3_run, tmp_path):
    import shutil

    out, argv = fig3_run
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    lines = (copy / "records.jsonl").read_bytes().splitlines(keepends=True)
    # Drop the last two records and leave a torn line, as a killed run would.
    (copy / "records.jsonl").write_bytes(b"".join(lines[:-2]) + lines[-2][:17])
    argv2 = [a if a != str(out) else str(copy) for a in argv]
    assert fig3_methods.main([*argv2, "--resume"]) == 0
    assert (copy / "results.json").read_bytes() == (out / "results.json").read_bytes()


def _without_timing(records: dict[str, dict]) -> dict[str, dict]:
    return {k: {f: v for f, v in d.items() if f != "planning_s"} for k, d in records.items()}


@pytest.mark.slow
def test_fig3_process_pool_equals_serial(fig3_run, tmp_path):
    """Two methods in a pool of two workers give the serial run's records and aggregates."""
    out, argv = fig3_run
    par = tmp_path / "par"
    argv2 = [a if a != str(out) else str(par) for a in argv]
    argv2[argv2.index("serial")] = "process"
    assert fig3_methods.main([*argv2, "--workers", "2", "--methods", "grop,petlon"]) == 0
    serial, pooled = _without_timing(read_records(out)), _without_timing(read_records(par))
    assert len(pooled) == 3 * 3
    assert pooled == {k: serial[k] for k in pooled}
    a = json.loads((out / "results.json").read_text())
    b = json.loads((par / "results.json").read_text())
    assert b["groups"] == a["groups"]
    assert b["by_method"] == {m: a["by_method"][m] for m in ("grop", "petlon")}


def test_fig3_refuses_another_configuration(fig3_run, capsys):
    out, argv = fig3_run
    bad = [*argv, "--seed", "3"]
    assert fig3_methods.main([*bad, "--resume"]) == 2
    assert "another configuration" in capsys.readouterr().err
    assert fig3_methods.main(bad) == 2
    assert "--resume" in capsys.readouterr().err


@pytest.mark.slow
def test_run_task_record_is_paired_across_methods(checkpoint):
    from grop_drake.world.scenario_io import LoadScenario, dump_scenario

    sc = LoadScenario()
    task = make_tasks(sc, 1, 1, 5, "unit")[0]
    ctx = Context.get(dump_scenario(sc), task.environment_json,
                      CheckpointRef.from_path(checkpoint))
    ev = ctx.fcn_evaluator()
    a = run_task(RunSpec("grop", 0.6), task, ctx, evaluator=ev).to_json()
    b = run_task(RunSpec("grop", 0.6), task, ctx, evaluator=ctx.fcn_evaluator()).to_json()
    assert {k: v for k, v in a.items() if k != "planning_s"} == \
        {k: v for k, v in b.items() if k != "planning_s"}
    slow = run_task(RunSpec("grop", 0.2), task, ctx, evaluator=ev).to_json()
    assert slow["time_s"] > a["time_s"]
    for r in (a, slow):
        assert set(r["seats"]) == {"t1", "t2", "t3"}
        assert r["completion_rate"] == pytest.approx(r["seats_set"] / 3, abs=1e-6)
        assert set(r["sides"].values()) <= {"south", "north"}
    # Paired noise: every method's first unload (pair 3) draws the same landing error, and
    # closed-loop GROP's first round is open-loop GROP's plan, so its first unload is identical.
    first = {m: plan_and_execute(RunSpec(m, 0.6), task, ctx,
                                 evaluator=ev if get_method(m).uses_fcn else None)[1].unloads[0]
             for m in ("grop", "petlon", "dvh", "grop_replan")}
    assert np.allclose(first["grop"].landed, first["grop_replan"].landed)
    assert first["grop"].success == first["grop_replan"].success
    moved = {m: np.asarray(u.landed) - np.asarray(u.goal) for m, u in first.items()
             if u.reason in ("ok", "base_collision", "unreachable", "no_motion")}
    errors = list(moved.values())
    assert all(np.allclose(e, errors[0]) for e in errors)


# -------------------------------------------------------------------------- replanning
def test_closed_loop_retries_once_and_follows_scene_changes():
    from grop_drake.planning.costs import CostModel
    from grop_drake.planning.evaluators import UniformEvaluator
    from grop_drake.planning.replanning import ClosedLoopGrop
    from grop_drake.task_planning import TaskDescription
    from grop_drake.trials.trial import TrialWorld
    from grop_drake.world.scenario_io import LoadScenario
    from grop_drake.world.scene import ChairPose, Environment, make_environment

    sc = LoadScenario()
    env = make_environment(sc, 5)
    world = TrialWorld(sc, env)
    targets = {"t1": np.array([-1.2, -0.3, 0.75]), "t2": np.array([0.0, 0.3, 0.75]),
               "t3": np.array([1.2, -0.05, 0.75])}
    ev = UniformEvaluator.from_scenario(0.5, sc)
    made = []

    class Recording(ClosedLoopGrop):
        def planner(self, seed, evaluator):
            made.append(evaluator)
            return super().planner(seed, evaluator)

    moved = Environment(env.seed, (*env.chairs, ChairPose(0.0, 1.0, -np.pi / 2)), env.table)
    world2 = TrialWorld(sc, moved)
    ev2 = UniformEvaluator.from_scenario(0.4, sc)
    loop = Recording(get_method("grop").planner, CostModel(0.6), seed=3, max_retries=1)
    res = loop.run(world, ev, TaskDescription.for_targets(tuple(targets)), targets, 11,
                   changes={0: (world2, ev2)}, record_paths=True)
    attempts = res.unload_attempts
    assert 3 <= len(attempts) <= 6 and len(res.rounds) == len(attempts)
    assert all(sum(a.is_unload for a in r.executed) == 1 for r in res.rounds)
    per_target = {t: [a for a in attempts if a.target_name == t] for t in targets}
    for tries in per_target.values():
        assert 1 <= len(tries) <= 2
        assert all(not a.success for a in tries[:-1])
    assert res.completion_rate == pytest.approx(sum(res.seats.values()) / 3)
    assert made[0] is ev and all(e is ev2 for e in made[1:])
    assert [a.index for a in res.actions] == list(range(len(res.actions)))
    # The execution time from first principles: every drive is the navigator's distance from
    # where the pair started to its goal at 0.6 m/s (none when the goal was refused), every
    # successful unload's arm time is its waypoints timed at half the UR5e joint speed limits,
    # every load takes the cost model's 1.7 s; round 0 drives in the first world, the later
    # rounds in the changed one.
    expected, loads = 0.0, 0
    for r in res.rounds:
        w = world if r.index == 0 else world2
        for a in r.executed:
            if not a.is_unload:
                loads += 1
                expected += 1.7
            if a.reason not in ("navigation_blocked", "no_goal") and not a.pair.navigate.is_stay:
                d = w.navigator.distance(a.start, a.goal)
                expected += d / 0.6
                # The driven path goes from the start to the goal and is never longer.
                path = np.asarray(a.base_path)
                assert np.allclose(path[0], a.start[:2]) and np.allclose(path[-1], a.goal[:2])
                assert np.linalg.norm(np.diff(path, axis=0), axis=1).sum() <= d + 1e-9
            if a.success and a.is_unload:
                q = np.asarray(a.arm_waypoints)
                assert np.allclose(q[0], Q_CARRY)
                expected += np.maximum(np.max(np.abs(np.diff(q, axis=0)) / (0.5 * V_MAX),
                                              axis=1), 1e-3).sum()
            elif a.is_unload:
                assert a.arm_duration == 0.0
    assert loads == 3
    assert res.total_time == pytest.approx(expected, rel=1e-9)


# ------------------------------------------------------------------------------ Table I
#: Table I of the paper (Zhang et al., Sec. V), written out: (completion rate, mean time s).
PAPER_TABLE_I = {"grop": {"0.2": (0.80, 166.16), "0.4": (0.82, 95.42), "0.8": (0.88, 59.56)},
                 "petlon": {"0.2": (0.63, 166.46), "0.4": (0.63, 93.23), "0.8": (0.63, 56.62)},
                 "dvh": {"0.2": (0.73, 204.04), "0.4": (0.73, 112.02), "0.8": (0.73, 66.01)}}


def test_table1_tiny(table1_run):
    out, argv = table1_run
    res = json.loads((out / "results.json").read_text())
    assert res["methods"] == ["grop", "grop_sharp", "petlon", "dvh"]
    assert res["velocities"] == [0.2, 0.4, 0.8]
    for m, per_v in PAPER_TABLE_I.items():
        for v, (cr, t) in per_v.items():
            assert res["paper"][m][v] == {"completion_rate": cr, "mean_time_s": t}
    assert all(p is None for p in res["paper"]["grop_sharp"].values())
    records = read_records(out)
    assert len(records) == 2 * 4 * 3
    for m in res["methods"]:
        for v in ("0.2", "0.4", "0.8"):
            rs = [records[f"run/{k}/{m}@v{v}"] for k in (0, 1)]
            assert all(r["velocity"] == float(v) and r["env_index"] == 0 for r in rs)
            s = res["by_method"][m][v]
            _assert_summary(s, _summary_by_hand(rs), f"{m}@{v}")
            n_sides = sum(len(r["sides"]) for r in rs)
            assert s["far_side_fraction"] == pytest.approx(
                sum(r["far_sides"] for r in rs) / n_sides, abs=5.1e-5)
            # Execution time = driven distance / v + arm time, per record (each rounded to
            # 6 decimals, the distance's rounding error grows by 1 / v).
            for r in rs:
                assert r["time_s"] == pytest.approx(
                    r["nav_distance_m"] / float(v) + r["arm_time_s"], abs=1e-5)
    # DVH ignores the cost, so it drives the same way at every speed: slower takes longer.
    dvh = {v: [records[f"run/{k}/dvh@v{v}"] for k in (0, 1)] for v in ("0.2", "0.8")}
    for slow, fast in zip(dvh["0.2"], dvh["0.8"], strict=True):
        for key in ("sides", "order", "seats", "nav_distance_m", "arm_time_s"):
            assert slow[key] == fast[key], key
    assert res["by_method"]["dvh"]["0.2"]["mean_time_s"] > \
        res["by_method"]["dvh"]["0.8"]["mean_time_s"]
    md = (out / "results.md").read_text()
    assert "(0.80 / 166.16)" in md and "(0.63 / 56.62)" in md and "(0.73 / 112.02)" in md
    assert (out / "table1_velocity.png").is_file()
    before = (out / "results.json").read_bytes()
    assert table1_velocity.main([*argv, "--resume"]) == 0
    assert (out / "results.json").read_bytes() == before


# ------------------------------------------------------------------------------- Fig. 4
def test_fig4_rule():
    def rec(s):
        return types.SimpleNamespace(sides=dict(zip(("t1", "t2", "t3"), s, strict=True)))

    same = ["south"] * 3
    other = ["north", "south", "south"]
    third = ["north", "north", "south"]
    records = {"grop": [rec(same), rec(other), rec(third)],
               "petlon": [rec(same), rec(same), rec(same)],
               "dvh": [rec(same), rec(same), rec(other)]}
    assert fig4_illustrative.choose_task(records, [0, 1, 2]) == (2, "pairwise different")
    records["dvh"][2] = rec(same)
    assert fig4_illustrative.choose_task(records, [0, 1, 2]) == (1, "GROP differs from both")
    records = {m: [rec(same)] for m in ("grop", "petlon", "dvh")}
    assert fig4_illustrative.choose_task(records, [0])[1].startswith("fallback")


def _fig4_rule_by_hand(sides: list[tuple[dict, dict, dict]]) -> tuple[int, str]:
    """Fig. 4's rule written out over (GROP, PETLON, DVH) side maps of the candidates."""
    for i, (g, p, d) in enumerate(sides):
        if g != p and g != d and p != d:
            return i, "pairwise different"
    for i, (g, p, d) in enumerate(sides):
        if g != p and g != d:
            return i, "GROP differs from both"
    for i, (g, p, d) in enumerate(sides):
        if g != p or g != d:
            return i, "GROP differs from one"
    return 0, "fallback: first candidate"


@pytest.fixture(scope="module")
def fig4_run(checkpoint, tmp_path_factory):
    out = tmp_path_factory.mktemp("fig4") / "run"
    assert fig4_illustrative.main(["--out", str(out), "--num_candidates", "3", "--num_envs", "2",
                                   "--checkpoint", checkpoint, "--executor", "serial",
                                   "--quiet", "--scenario_text", SCENARIO_TEXT]) == 0
    return out, None


@pytest.mark.slow
def test_fig4_tiny(fig4_run):
    out, _ = fig4_run
    res = json.loads((out / "results.json").read_text())
    records = read_records(out)
    sides = [tuple(records[f"run/{k}/{m}"]["sides"] for m in ("grop", "petlon", "dvh"))
             for k in range(3)]
    assert (res["task"], res["rule"]) == _fig4_rule_by_hand(sides)
    assert set(res["methods"]) == {"grop", "grop_sharp", "petlon", "dvh"}
    for m, shown in res["methods"].items():
        r = records[f"run/{res['task']}/{m}"]
        assert {k: r[k] for k in shown} == shown  # the replay reproduced the record
    assert (out / "fig4_illustrative.png").read_bytes()[:4] == b"\x89PNG"
    assert sorted(res["side_feasibility"]) == [f"{t}/{s}" for t in ("t1", "t2", "t3")
                                              for s in ("north", "south")]
    grop = records[f"run/{res['task']}/grop"]["side_feasibility"]
    for key, f in res["side_feasibility"].items():
        t, s = key.split("/")
        assert f == pytest.approx(grop[t][s], abs=5.1e-5)


# ------------------------------------------------------------------------ loading demo
def test_loading_demo_paper_arithmetic(tmp_path, capsys):
    from grop_drake.studies.loading import paper_values

    v = paper_values(PAPER_R)
    assert v["T1"]["sides"]["south"]["utility"] == pytest.approx(7.6, abs=0.05)
    assert v["T1"]["sides"]["east"]["utility"] == pytest.approx(9.5, abs=0.05)
    assert v["T1"]["sides"]["south"]["cost"] == pytest.approx(7.5, abs=0.05)
    assert v["T1"]["sides"]["east"]["cost"] == pytest.approx(19.3, abs=0.05)
    assert v["T1"]["decision"] == "east"
    assert v["T2"]["sides"]["south"]["utility"] == pytest.approx(13.3, abs=0.05)
    assert v["T2"]["decision"] == "south"
    assert loading_demo.main(["--out", str(tmp_path), "--paper_values", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["T1"]["decision"] == "east" and printed["T2"]["decision"] == "south"


@pytest.fixture(scope="module")
def loading_run(checkpoint, tmp_path_factory):
    out = tmp_path_factory.mktemp("ld") / "run"
    argv = ["--out", str(out), "--trials", "1", "--executions", "1", "--checkpoint",
            checkpoint, "--executor", "serial", "--quiet"]
    assert loading_demo.main(argv) == 0
    return out, argv


@pytest.mark.slow
def test_loading_demo_tiny(loading_run, capsys):
    out, argv = loading_run
    res = json.loads((out / "results.json").read_text())
    for t in ("T1", "T2"):
        for e in ("mc", "fcn"):
            est = res["trials"][t]["estimators"][e]
            u = {}
            for side in ("south", "east"):
                d = est["sides"][side]
                assert 0 <= d["feasibility"] <= 1
                assert d["cost"] > 0
                u[side] = 40 * d["feasibility"] - d["cost"]
                assert d["utility"] == pytest.approx(u[side], abs=0.01)
            # The decision is the side of the larger U.
            assert est["decision"] == max(u, key=u.get)
    # The T1 box blocks part of the south side: fewer free candidate cells than in T2.
    assert res["trials"]["T1"]["regions"]["south"] < res["trials"]["T2"]["regions"]["south"]
    assert (out / "loading_demo.png").is_file()
    before = (out / "results.json").read_bytes()
    assert loading_demo.main([*argv, "--resume", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert {t: {e: v["decision"] for e, v in r.items()} for t, r in printed.items()} == \
        {t: {e: v["decision"] for e, v in r["estimators"].items()}
         for t, r in res["trials"].items()}
    assert (out / "results.json").read_bytes() == before


# ------------------------------------------------------------------ sweep and report
def test_tradeoff_tiny(tradeoff_run):
    out, _ = tradeoff_run
    res = json.loads((out / "results.json").read_text())
    records = read_records(out)
    e = res["by_velocity"]["0.4"]
    assert set(e["grop"]) == {"10", "80"} and set(e["baselines"]) == {"petlon", "dvh"}
    for R in ("10", "80"):
        rs = [records[f"run/{k}/grop@v0.4@R{R}"] for k in (0, 1)]
        assert all(r["R"] == float(R) for r in rs)
        _assert_summary(e["grop"][R], _summary_by_hand(rs), f"grop R={R}")
    for b in ("petlon", "dvh"):
        _assert_summary(e["baselines"][b],
                        _summary_by_hand([records[f"run/{k}/{b}@v0.4"] for k in (0, 1)]), b)
    best = max(s["completion_rate"] for s in e["baselines"].values())
    assert e["grop_R_dominating"] == [
        R for R in ("10", "80") if e["grop"][R]["completion_rate"] > best
        and e["grop"][R]["mean_time_s"] <= e["baselines"]["dvh"]["mean_time_s"]]
    assert (out / "tradeoff_sweep.png").is_file()


def test_report_sections_by_hand():
    """Table I, Fig. 4 and the loading demo sections on hand-made results."""
    t1 = {"velocities": [0.2, 0.8], "methods": ["grop", "grop_sharp"],
          "by_method": {"grop": {"0.2": {"completion_rate": 0.5, "mean_time_s": 100.0,
                                         "mean_unload_fea": 0.25, "far_side_fraction": 0.0},
                                 "0.8": {"completion_rate": 2 / 3, "mean_time_s": 30.125,
                                         "mean_unload_fea": 0.5, "far_side_fraction": 1 / 3}},
                        "grop_sharp": {"0.2": {"completion_rate": 1.0, "mean_time_s": 99.5},
                                       "0.8": {"completion_rate": 0.0, "mean_time_s": 31.0}}},
          "paper": {"grop": {"0.2": {"completion_rate": 0.8, "mean_time_s": 166.16},
                             "0.8": {"completion_rate": 0.88, "mean_time_s": 59.56}},
                    "grop_sharp": {"0.2": None, "0.8": None}},
          "settings": {"num_tasks": 2, "env_index": 0, "env_seed": 7, "chairs": 4},
          "grop_highest_completion": {"0.2": True, "0.8": False}}
    lines = report.table1_section(t1)
    assert lines[0] == ("2 tasks in evaluation environment 0 (env seed 7, 4 chairs); "
                        "completion rate / mean execution time (s):")
    assert "| 0.2 m/s | 0.50 / 100.00 | 0.80 / 166.16 | 1.00 / 99.50 | - |" in lines[2]
    assert "| 0.8 m/s | 0.67 / 30.12 | 0.88 / 59.56 | 0.00 / 31.00 | - |" in lines[2]
    assert "| 0.2 m/s | 0.250 | 0.000 | yes |" in lines[-1]
    assert "| 0.8 m/s | 0.500 | 0.333 | **no** |" in lines[-1]
    # Table I over K environments says so instead of naming environment 0.
    k10 = {**t1, "settings": {**t1["settings"], "num_tasks": 600, "num_envs": 10}}
    assert report.table1_section(k10)[0] == (
        "600 tasks over 10 evaluation environments (the paper used one; task k in environment "
        "k mod 10); completion rate / mean execution time (s):")

    f4 = {"task": 2, "candidates": 5, "rule": "GROP differs from both",
          "methods": {"grop": {"sides": {"t2": "north", "t1": "south"},
                               "seats": {"t1": True, "t2": False}, "nav_distance_m": 12.34,
                               "time_s": 33.06}},
          "side_feasibility": {"t1/north": 0.1, "t1/south": 0.625}}
    lines = report.fig4_section(f4)
    assert lines[0].startswith("Task 2 of 5 candidates, picked by the rule (clause: *GROP "
                               "differs from both*)")
    assert "| GROP | t1:S t2:N | 1/2 | 12.3 m | 33.1 s |" in lines[2]
    assert lines[-1] == "FCN Fea^t per side: t1/north 0.100, t1/south 0.625."

    side = {"feasibility": 0.5, "distance_m": 3.0, "cost": 5.0, "utility": 15.0}
    east = {"feasibility": 0.25, "distance_m": 12.0, "cost": 20.0, "utility": -10.0}
    from grop_drake.studies.loading import paper_values

    ld = {"decide": "mc", "paper": paper_values(PAPER_R),
          "trials": {"T1": {"estimators": {"mc": {"sides": {"south": side, "east": east},
                                                  "decision": "south",
                                                  "executed": {"success_rate": 0.5}}}}}}
    lines = report.loading_section(ld)
    table = lines[2]
    assert "| T1 | mc (decides) | 0.500 / 3.0 m / 5.0 / 15.0 | 0.250 / 12.0 m / 20.0 / -10.0 " \
           "| south | 0.50 |" in table
    # The paper's row: Fea^t / drive / C = drive / 0.6 m/s / U as printed in the paper.
    assert "| T1 | paper | 0.377 / 4.5 m / 7.5 / 7.6 | 0.721 / 11.6 m / 19.3 / 9.5 | east |" \
        in table
    # The paper's arithmetic by hand: U = 40 F - d / 0.6.
    assert lines[-1] == ("The paper's arithmetic through `score_plan`: T1: south U = 7.58, "
                         "east U = 9.51 -> east (paper east); T2: south U = 13.30, east U = "
                         "9.51 -> south (paper south).")


@pytest.mark.slow
def test_report(fig3_run, table1_run, fig4_run, loading_run, tradeoff_run, tmp_path):
    runs = [fig3_run[0], table1_run[0], fig4_run[0], loading_run[0], tradeoff_run[0]]
    doc = tmp_path / "docs" / "results.md"
    assert report.main(["--runs", *map(str, runs), "--out", str(doc)]) == 0
    text = doc.read_text()
    heads = ["## Fig. 3: GROP vs. baselines by difficulty", "## Table I: robot velocity",
             "## Fig. 4: illustrative trials", "## Fig. 5: loading demo (T1, T2) in simulation",
             "## Beyond the paper: R x velocity sweep and closed-loop replanning",
             "## Where we differ from the paper, and why"]
    at = [text.index(h) for h in heads]
    assert at == sorted(at)
    for name in ("fig3_methods", "table1_velocity", "fig4_illustrative", "loading_demo",
                 "tradeoff_sweep"):
        assert (doc.parent / "figures" / f"{name}.png").is_file()
        assert f"![{name}.png](figures/{name}.png)" in text
    # Table I: ours beside the paper's, per velocity.
    t1 = json.loads((table1_run[0] / "results.json").read_text())
    table1 = text[at[1]:at[2]]
    for v, paper in (("0.2", "0.80 / 166.16"), ("0.4", "0.82 / 95.42"), ("0.8", "0.88 / 59.56")):
        g = t1["by_method"]["grop"][v]
        assert f"| {v} m/s | {g['completion_rate']:.2f} / {g['mean_time_s']:.2f} | {paper} |" \
            in table1
    # Fig. 4: the chosen task and every method's sides and seats.
    f4 = json.loads((fig4_run[0] / "results.json").read_text())
    fig4 = text[at[2]:at[3]]
    assert f"Task {f4['task']} of 3 candidates" in fig4
    for m, r in f4["methods"].items():
        sides = " ".join(f"{t}:{s[0].upper()}" for t, s in sorted(r["sides"].items()))
        assert f"| {sides} | {sum(r['seats'].values())}/3 |" in fig4, m
    # The loading demo: the paper's row and the decisions of the run.
    ld = json.loads((loading_run[0] / "results.json").read_text())
    loading = text[at[3]:at[4]]
    assert "| T2 | paper | 0.520 / 4.5 m / 7.5 / 13.3 | 0.721 / 11.6 m / 19.3 / 9.5 | south |" \
        in loading
    for t, r in ld["trials"].items():
        mc = r["estimators"]["mc"]
        assert f"| {t} | mc (decides) |" in loading and f"| {mc['decision']} |" in loading
    discussion = text[at[5]:]
    assert "**Velocity (Table I).**" in discussion and "**Loading demo.**" in discussion

"""Tiny versions of every paper experiment: outputs, JSON schema, resumability, seeds."""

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
    tradeoff_sweep,
)
from grop_drake.evaluation.aggregate import GROUPS
from grop_drake.evaluation.context import Context
from grop_drake.evaluation.disjoint import check_eval_train_disjoint
from grop_drake.evaluation.methods import get_method
from grop_drake.evaluation.paper import PAPER_TABLE1
from grop_drake.evaluation.run import plan_and_execute, run_task
from grop_drake.evaluation.store import StudyError
from grop_drake.evaluation.tasks import eval_environment_seed, make_tasks
from grop_drake.learning.checkpoint import CheckpointRef


@pytest.fixture(scope="module")
def checkpoint(tiny_checkpoint):
    """The shared tiny real checkpoint (tests/conftest.py), as a path string."""
    return str(tiny_checkpoint)


@pytest.fixture(scope="module")
def fig3_run(checkpoint, tmp_path_factory):
    out = tmp_path_factory.mktemp("fig3") / "run"
    argv = ["--out", str(out), "--num_tasks", "6", "--num_envs", "2", "--trials", "2",
            "--checkpoint", checkpoint, "--executor", "serial", "--quiet", "--chunk", "2"]
    assert fig3_methods.main(argv) == 0
    return out, argv


# ------------------------------------------------------------------------------- seeds
def test_eval_environments_are_not_training_environments():
    from grop_drake.dataset.collect import environment_seed

    train = {environment_seed(r, e) for r in range(20) for e in range(100)}
    evals = {eval_environment_seed(r, e) for r in range(20) for e in range(100)}
    assert not train & evals
    assert len(evals) == 2000


def test_disjointness_check_reads_the_training_dataset(tmp_path, make_tiny_checkpoint):
    from grop_drake.dataset.collect import CollectParams, collect_dataset, environment_seed
    from grop_drake.dataset.store import manifest_digest
    from grop_drake.scenario import LoadScenario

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
    from grop_drake.scenario import LoadScenario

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


# --------------------------------------------------------------------------------- Fig. 3
def test_fig3_outputs_schema_and_resume(fig3_run):
    out, argv = fig3_run
    for name in ("results.json", "results.md", "fig3_methods.png", "records.jsonl",
                 "config.json", "run_info.json"):
        assert (out / name).is_file(), name
    assert (out / "fig3_methods.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    res = json.loads((out / "results.json").read_text())
    assert res["methods"] == list(fig3_methods.DEFAULT_METHODS)
    assert sum(res["groups"][g]["tasks"] for g in GROUPS) == 6
    for m in res["methods"]:
        for g in (*GROUPS, "all"):
            s = res["by_method"][m][g]
            assert isinstance(s["completion_rate"], float) and 0 <= s["completion_rate"] <= 1
            assert isinstance(s["mean_time_s"], float) and s["mean_time_s"] > 0
            assert isinstance(s["tasks"], int) and isinstance(s["completion_std"], float)
        assert "ellipse" in res["by_method"][m]["easy"]
    assert res["disjointness"]["disjoint"] is True
    # Easy has at least the feasible area of Hard.
    assert res["groups"]["easy"]["area_m2_min"] >= res["groups"]["hard"]["area_m2_max"]
    records = (out / "records.jsonl").read_text().splitlines()
    assert len(records) == 6 * (len(res["methods"]) + 1)
    before = (out / "results.json").read_bytes()
    assert fig3_methods.main([*argv, "--resume"]) == 0
    assert (out / "results.json").read_bytes() == before
    assert len((out / "records.jsonl").read_text().splitlines()) == len(records)
    runs = json.loads((out / "run_info.json").read_text())["invocations"]
    assert runs[-1]["units_computed"] == 0
    md = (out / "results.md").read_text()
    assert "Wall time" in md and "disjoint = True" in md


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


def test_fig3_process_pool_equals_serial(fig3_run, tmp_path):
    out, argv = fig3_run
    par = tmp_path / "par"
    argv2 = [a if a != str(out) else str(par) for a in argv]
    argv2[argv2.index("serial")] = "process"
    assert fig3_methods.main([*argv2, "--workers", "2"]) == 0
    assert (par / "results.json").read_bytes() == (out / "results.json").read_bytes()


def test_fig3_refuses_another_configuration(fig3_run, capsys):
    out, argv = fig3_run
    bad = [*argv[:-2], "--seed", "3"]
    assert fig3_methods.main([*bad, "--resume"]) == 2
    assert "another configuration" in capsys.readouterr().err
    assert fig3_methods.main(bad) == 2
    assert "--resume" in capsys.readouterr().err


def test_run_task_record_is_paired_across_methods(checkpoint):
    from grop_drake.scenario import LoadScenario, dump_scenario

    sc = LoadScenario()
    task = make_tasks(sc, 1, 1, 5, "unit")[0]
    ctx = Context.get(dump_scenario(sc), task.environment_json,
                      CheckpointRef.from_path(checkpoint))
    ev = ctx.fcn_evaluator()
    grop = get_method("grop")
    a = run_task(grop, task, 0.6, ctx, evaluator=ev).to_json()
    b = run_task(grop, task, 0.6, ctx, evaluator=ctx.fcn_evaluator()).to_json()
    assert {k: v for k, v in a.items() if k != "planning_s"} == \
        {k: v for k, v in b.items() if k != "planning_s"}
    slow = run_task(grop, task, 0.2, ctx, evaluator=ev).to_json()
    assert slow["time_s"] > a["time_s"]
    for r in (a, slow):
        assert set(r["seats"]) == {"t1", "t2", "t3"}
        assert r["completion_rate"] == pytest.approx(r["seats_set"] / 3, abs=1e-6)
        assert set(r["sides"].values()) <= {"south", "north"}
    # Paired noise: every method's first unload (pair 3) draws the same landing error, and
    # closed-loop GROP's first round is open-loop GROP's plan, so its first unload is identical.
    first = {m: plan_and_execute(get_method(m), task, 0.6, ctx,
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
    from grop_drake.planning.grop import Grop
    from grop_drake.planning.replanning import ClosedLoopGrop
    from grop_drake.scenario import LoadScenario
    from grop_drake.scene import ChairPose, Environment, make_environment
    from grop_drake.task_planning import TaskDescription
    from grop_drake.trial import TrialWorld

    sc = LoadScenario()
    env = make_environment(sc, 5)
    world = TrialWorld(sc, env)
    targets = {"t1": np.array([-1.2, -0.3, 0.75]), "t2": np.array([0.0, 0.3, 0.75]),
               "t3": np.array([1.2, -0.05, 0.75])}
    ev = UniformEvaluator.from_scenario(0.5, sc)
    made = []

    def make(seed, evaluator):
        made.append(evaluator)
        return Grop(evaluator, CostModel(0.6), get_method("grop").planner, seed)

    moved = Environment(env.seed, (*env.chairs, ChairPose(0.0, 1.0, -np.pi / 2)), env.table)
    world2 = TrialWorld(sc, moved)
    ev2 = UniformEvaluator.from_scenario(0.4, sc)
    loop = ClosedLoopGrop(make, seed=3, max_retries=1)
    res = loop.run(world, ev, TaskDescription.for_targets(tuple(targets)), targets, 11,
                   changes={0: (world2, ev2)})
    attempts = res.unload_attempts
    assert 3 <= len(attempts) <= 6 and len(res.rounds) == len(attempts)
    assert all(sum(a.is_unload for a in r.executed) == 1 for r in res.rounds)
    per_target = {t: [a for a in attempts if a.target_name == t] for t in targets}
    for tries in per_target.values():
        assert 1 <= len(tries) <= 2
        assert all(not a.success for a in tries[:-1])
    assert res.completion_rate == pytest.approx(sum(res.seats.values()) / 3)
    assert made[0] is ev and all(e is ev2 for e in made[1:])
    assert res.total_time == pytest.approx(res.execution().total_time)
    assert [a.index for a in res.actions] == list(range(len(res.actions)))


# ------------------------------------------------------------------------------ Table I
def test_table1_tiny(checkpoint, tmp_path):
    out = tmp_path / "t1"
    argv = ["--out", str(out), "--num_tasks", "2", "--checkpoint", checkpoint, "--executor",
            "serial", "--quiet"]
    assert table1_velocity.main(argv) == 0
    res = json.loads((out / "results.json").read_text())
    for m in ("grop", "petlon", "dvh"):
        for v in ("0.2", "0.4", "0.8"):
            s = res["by_method"][m][v]
            assert isinstance(s["completion_rate"], float) and s["mean_time_s"] > 0
            assert res["paper"][m][v]["completion_rate"] == PAPER_TABLE1[m][float(v)][0]
    # Slower robots take longer with the same plans' kind.
    assert res["by_method"]["dvh"]["0.2"]["mean_time_s"] > \
        res["by_method"]["dvh"]["0.8"]["mean_time_s"]
    assert 0 <= res["by_method"]["grop"]["0.8"]["far_side_fraction"] <= 1
    md = (out / "results.md").read_text()
    assert "(0.80 / 166.16)" in md and "(0.63 / 56.62)" in md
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


def test_fig4_tiny(checkpoint, tmp_path):
    out = tmp_path / "f4"
    assert fig4_illustrative.main(["--out", str(out), "--num_candidates", "3", "--num_envs", "2",
                                   "--checkpoint", checkpoint, "--executor", "serial",
                                   "--quiet"]) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["task"] in (0, 1, 2)
    assert set(res["methods"]) == {"grop", "grop_sharp", "petlon", "dvh"}
    assert (out / "fig4_illustrative.png").read_bytes()[:4] == b"\x89PNG"
    assert len(res["side_feasibility"]) == 6


# ------------------------------------------------------------------------ loading demo
def test_loading_demo_paper_arithmetic(tmp_path, capsys):
    from grop_drake.evaluation.loading import paper_values

    v = paper_values()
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


def test_loading_demo_tiny(checkpoint, tmp_path, capsys):
    out = tmp_path / "ld"
    argv = ["--out", str(out), "--trials", "2", "--executions", "2", "--checkpoint",
            checkpoint, "--executor", "serial", "--quiet", "--json"]
    assert loading_demo.main(argv) == 0
    printed = json.loads(capsys.readouterr().out)
    for t in ("T1", "T2"):
        for e in ("mc", "fcn"):
            est = printed[t][e]
            assert est["decision"] in ("south", "east")
            for side in ("south", "east"):
                d = est["sides"][side]
                assert 0 <= d["feasibility"] <= 1
                assert d["cost"] > 0 and d["utility"] == pytest.approx(
                    40 * d["feasibility"] - d["cost"], abs=0.01)
    res = json.loads((out / "results.json").read_text())
    # The T1 box blocks part of the south side: fewer free candidate cells than in T2.
    assert res["trials"]["T1"]["regions"]["south"] < res["trials"]["T2"]["regions"]["south"]
    assert (out / "loading_demo.png").is_file()
    before = (out / "results.json").read_bytes()
    assert loading_demo.main([*argv, "--resume"]) == 0
    assert (out / "results.json").read_bytes() == before


# ------------------------------------------------------------------ sweep and report
def test_tradeoff_and_report(checkpoint, fig3_run, tmp_path):
    out = tmp_path / "ts"
    assert tradeoff_sweep.main(["--out", str(out), "--num_tasks", "2", "--num_envs", "1",
                                "--R", "10,80", "--velocities", "0.4", "--checkpoint",
                                checkpoint, "--executor", "serial", "--quiet"]) == 0
    res = json.loads((out / "results.json").read_text())
    e = res["by_velocity"]["0.4"]
    assert set(e["grop"]) == {"10", "80"} and set(e["baselines"]) == {"petlon", "dvh"}
    assert (out / "tradeoff_sweep.png").is_file()
    doc = tmp_path / "docs" / "results.md"
    assert report.main(["--runs", str(fig3_run[0]), str(out), "--out", str(doc)]) == 0
    text = doc.read_text()
    assert "Fig. 3" in text and "Where we differ from the paper" in text
    assert (doc.parent / "figures" / "fig3_methods.png").is_file()
    assert (doc.parent / "figures" / "tradeoff_sweep.png").is_file()

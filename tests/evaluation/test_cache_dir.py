"""``--cache_dir``: from the study flags to the setup, to every work unit (of a plain study and
of the sensitivity study), to the IRM evaluator a worker plans GROP-IRM with; refused inside
``--out`` or when it is a file. Caches change no record (the study identity has no cache)."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from experiments import fig3_methods
from grop_drake.cli.study import add_study_arguments, setup_from_args
from grop_drake.evaluation import run as run_module
from grop_drake.evaluation import study as study_module
from grop_drake.evaluation.run import ExecutorSettings, RunSpec, TaskUnit, run_task_unit
from grop_drake.evaluation.study import StudyPlan, StudySetup, run_study
from grop_drake.evaluation.tasks import make_tasks
from grop_drake.planning.config import PAPER_R
from grop_drake.planning.reachability import IrmEvaluator
from grop_drake.studies.sensitivity import axes as axes_module
from grop_drake.studies.sensitivity.axes import make_axes, plan_sensitivity, run_sensitivity
from grop_drake.world.scenario_io import LoadScenario, dump_scenario


@pytest.fixture(scope="module")
def scenario():
    return LoadScenario()


def _setup(scenario, out: Path, cache_dir: Path | None) -> StudySetup:
    return StudySetup(scenario, dump_scenario(scenario), None, 0, out, "new",
                      ExecutorSettings("serial", 1, None, False), None, "test", cache_dir)


def _capture_units(monkeypatch, module) -> list[TaskUnit]:
    seen: list[TaskUnit] = []

    def fake_run_units(store, units, settings, desc="tasks", fn=None):
        seen.extend(units)
        return 0.0

    monkeypatch.setattr(module, "run_units", fake_run_units)
    return seen


def test_the_flag_reaches_the_setup(tmp_path):
    parser = argparse.ArgumentParser()
    add_study_arguments(parser, checkpoint=False)
    for argv, want in ((["--out", str(tmp_path / "o"), "--cache_dir", str(tmp_path / "c")],
                        tmp_path / "c"), (["--out", str(tmp_path / "o")], None)):
        setup = setup_from_args(parser.parse_args(argv), "experiments.x", argv, checkpoint=False)
        assert setup.cache_dir == want
        assert "cache" not in str(setup.identity("x"))


@pytest.mark.parametrize("cache_dir", [None, "cache"])
def test_run_study_gives_every_unit_the_cache_dir(scenario, tmp_path, monkeypatch, cache_dir):
    cache = tmp_path / cache_dir if cache_dir else None
    seen = _capture_units(monkeypatch, study_module)
    tasks = make_tasks(scenario, 2, 1, 0, "cache_dir_test")
    plan = StudyPlan("cache_dir_test", tasks, [RunSpec("grop_irm", 0.6)])
    run_study(_setup(scenario, tmp_path / "out", cache), plan).close()
    assert len(seen) == 2 and all(u.cache_dir == cache for u in seen)


@pytest.mark.parametrize("cache_dir", [None, "cache"])
def test_the_sensitivity_study_gives_every_unit_the_cache_dir(scenario, tmp_path, monkeypatch,
                                                              cache_dir):
    cache = tmp_path / cache_dir if cache_dir else None
    seen = _capture_units(monkeypatch, axes_module)
    setup = _setup(scenario, tmp_path / "out", cache)
    plan = plan_sensitivity(setup, make_axes(["reach"], reach_radii=[0.85]),
                            ("grop", "petlon", "grop_irm"), 1, 1, R=PAPER_R)
    run_sensitivity(setup, plan).close()
    assert len(seen) == 1 and seen[0].cache_dir == cache
    assert [r.method for r in seen[0].runs] == ["grop", "petlon", "grop_irm"]


def test_the_worker_plans_grop_irm_with_the_units_cache_dir(scenario, tmp_path, monkeypatch):
    seen = []

    class Record:
        def to_json(self):
            return {}

    def fake_run_task(run, task, context, *, evaluator=None, gt=None, task_planner=None):
        seen.append((run.method, evaluator))
        return Record()

    monkeypatch.setattr(run_module, "run_task", fake_run_task)
    task = make_tasks(scenario, 1, 1, 0, "cache_dir_test")[0]
    runs = (RunSpec("grop_irm", 0.6), RunSpec("petlon", 0.6))
    run_task_unit(TaskUnit(dump_scenario(scenario), None, task, runs, cache_dir=tmp_path))
    (m, irm), (_, uniform) = seen
    assert m == "grop_irm" and isinstance(irm, IrmEvaluator) and irm.cache_dir == tmp_path
    assert not isinstance(uniform, IrmEvaluator)
    seen.clear()
    run_task_unit(TaskUnit(dump_scenario(scenario), None, task, runs[:1]))
    assert seen[0][1].cache_dir is None


@pytest.mark.parametrize("where", ["inside", "same", "file"])
def test_a_bad_cache_dir_exits_2_with_one_line_and_leaves_nothing(tmp_path, capsys, where):
    out = tmp_path / "out"
    cache = {"inside": out / "cache", "same": out, "file": tmp_path / "file"}[where]
    if where == "file":
        cache.write_text("x")
    rc = fig3_methods.main(["--out", str(out), "--cache_dir", str(cache), "--quiet",
                            "--num_tasks", "1", "--num_envs", "1"])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: --cache_dir"), err
    assert not out.exists()

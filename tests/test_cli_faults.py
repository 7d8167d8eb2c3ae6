"""Hostile and careless input, as a suite: each case is one clear line and exit status 2 (or
a documented behaviour), nothing half-written is left behind, nothing unverified is used.

Worker processes dying with their parent (kill -9 / -TERM) are in test_worker_faults.py.
"""

from __future__ import annotations

import json
import math
import shutil
import sys
import time

import numpy as np
import pytest

from experiments import collect_dataset as collect_cli
from experiments import evaluate_fcn, fig3_methods, report, train_fcn
from grop_drake import demo, view
from grop_drake.dataset.store import DatasetError, load_dataset
from grop_drake.evaluation.store import ResultStore, StudyError
from grop_drake.fileio import FolderLock
from grop_drake.learning.checkpoint import CheckpointError, CheckpointRef, load_checkpoint
from grop_drake.world.scenario import ScenarioError
from grop_drake.world.scenario_io import LoadScenario

TINY_COLLECT = ["--num_envs", "3", "--tasks_per_env", "1", "--grid", "2x2", "--trials", "1",
                "--executor", "serial", "--quiet"]


def one_line_error(capsys, rc, *fragments):
    """Asserts a user-error exit: status 2, exactly one non-empty stderr line, no traceback,
    naming every fragment."""
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert rc == 2, err
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    for f in fragments:
        assert f in err[0], (f, err[0])
    return err[0]


# ---------------------------------------------------------------- scenarios and worlds
@pytest.mark.parametrize("text, fragment", [
    ("{noise: {sigma_xy: .inf}}", "noise.sigma_xy"),
    ("{noise: {sigma_theta: .inf}}", "noise.sigma_theta"),
    ("{noise: {sigma_xy: -0.1}}", "noise.sigma_xy"),
    ("{environment: {seat_pitch: 0}}", "environment.seat_pitch"),
    ("{environment: {seat_pitch: .nan}}", "environment.seat_pitch"),
    ("{environment: {along_jitter: -0.1}}", "environment.along_jitter"),
    ("{environment: {yaw_jitter: .inf}}", "environment.yaw_jitter"),
    ("{environment: {edge_gap_range: [0.5, 0.2]}}", "environment.edge_gap_range"),
    ("{navigation: {velocity: 0}}", "navigation.velocity"),
    ("{navigation: {resolution: 1.0e-9}}", "navigation.resolution"),
    ("{camera: {width: 100000}}", "camera.width"),
    ("{label_grid: {pitch_along: .nan}}", "label_grid.pitch_along"),
    ("{manipulation: {rrt_max_checks: -1}}", "manipulation.rrt_max_checks"),
    ("{targets: {placement: everywhere}}", "targets.placement"),
    ("{loading_poses: {south: [0, 0]}}", "loading_poses.south"),
    ("{noise: [}", "--scenario_text"),
    ("{bogus: 1}", "bogus"),
])
def test_bad_scenario_values_are_one_line_errors(text, fragment, capsys, tmp_path):
    # The library names its argument (``scenario_text``), the command line its flag.
    with pytest.raises(ScenarioError, match=fragment.lstrip("-").replace(".", r"\.")) as e:
        LoadScenario(scenario_text=text)
    assert "--" not in str(e.value).split(":")[0]
    out = tmp_path / "ds"
    rc = collect_cli.main(["--out", str(out), *TINY_COLLECT, "--scenario_text", text])
    one_line_error(capsys, rc, fragment)
    assert not out.exists(), "a refused run claimed its output folder"


def test_unknown_scenario_name_lists_the_valid_ones(capsys, tmp_path):
    rc = fig3_methods.main(["--out", str(tmp_path / "f"), "--scenario_name", "nosuch"])
    one_line_error(capsys, rc, "unknown scenario name 'nosuch'", "banquet_shifted")


def test_invalid_yaml_file_is_a_scenario_error(tmp_path):
    bad = tmp_path / "bad.scenarios.yaml"
    bad.write_text("banquet: {directives: [\n")
    with pytest.raises(ScenarioError, match="bad.scenarios.yaml"):
        LoadScenario(filename=bad, scenario_name="banquet")


@pytest.mark.parametrize("pose, fragment", [
    ("[0.0, 0.0, 0.0]", "robot_start"),        # inside the banquet table
    ("[1.0e3, 0.0, 0.0]", "robot_start"),      # outside the room
])
def test_impossible_start_is_refused_before_any_work(pose, fragment, capsys, tmp_path):
    out = tmp_path / "run"
    rc = fig3_methods.main(["--out", str(out), "--scenario_text", f"{{robot_start: {pose}}}",
                            "--num_tasks", "3", "--executor", "serial", "--quiet"])
    one_line_error(capsys, rc, fragment)
    assert not out.exists()


def test_loading_pose_out_of_reach(capsys, tmp_path):
    rc = demo.main(["--out", str(tmp_path / "d"), "--scenario_text",
                    "{loading_poses: {south: [3.0, -2.0, 0.0]}}"])
    one_line_error(capsys, rc, "loading_poses.south", "cannot reach")


def test_directives_that_include_themselves_or_climb_out(tmp_path, capsys):
    loop = tmp_path / "loop.dmd.yaml"
    loop.write_text(f"directives:\n- add_directives:\n    file: {loop}\n")
    scenarios = tmp_path / "s.scenarios.yaml"
    scenarios.write_text(f"loop:\n  directives:\n  - add_directives:\n      file: {loop}\n"
                         f"climb:\n  directives:\n  - add_model:\n      name: x\n"
                         f"      file: package://grop_drake/../../../etc/passwd\n")
    for name, fragment in (("loop", "include themselves"), ("climb", "leaves its package")):
        rc = demo.main(["--out", str(tmp_path / name), "--scenario_file", str(scenarios),
                        "--scenario_name", name])
        one_line_error(capsys, rc, fragment)


# ------------------------------------------------------------------------- flags
@pytest.mark.parametrize("argv, fragment", [
    (["--R", "nan"], "--R"),
    (["--R", "-1"], "--R"),
    (["--num_tasks", "0"], "--num_tasks"),
    (["--trials", "x"], "--trials"),
    (["--methods", "grop,astar"], "astar"),
    (["--judge", "simulated"], "--judge"),
])
def test_bad_numeric_flags_fail_before_any_work(argv, fragment, capsys, tmp_path):
    out = tmp_path / "run"
    with pytest.raises(SystemExit) as e:
        fig3_methods.main(["--out", str(out), *argv])
    one_line_error(capsys, e.value.code, fragment)
    assert not out.exists()


def test_collect_refuses_an_unknown_judge(capsys, tmp_path):
    with pytest.raises(SystemExit) as e:
        collect_cli.main(["--out", str(tmp_path / "ds"), *TINY_COLLECT, "--judge", "sim"])
    one_line_error(capsys, e.value.code, "--judge", "kinematic")
    assert not (tmp_path / "ds").exists()


def test_dead_dask_scheduler_fails_fast(capsys, tmp_path):
    start = time.perf_counter()
    rc = collect_cli.main(["--out", str(tmp_path / "ds"), *TINY_COLLECT[:-3],
                           "--executor", "dask", "--scheduler", "tcp://127.0.0.1:9", "--quiet"])
    one_line_error(capsys, rc, "cannot reach the Dask scheduler")
    assert time.perf_counter() - start < 20


def test_missing_dask_names_the_extra(capsys, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    rc = collect_cli.main(["--out", str(tmp_path / "ds"), *TINY_COLLECT[:-3],
                           "--executor", "dask", "--quiet"])
    one_line_error(capsys, rc, "pip install 'grop_drake[dask]'")


def test_demo_caps_the_target_count(capsys, tmp_path):
    many = ";".join(f"{x:.1f},0.0" for x in np.linspace(-2.0, 2.0, 8))
    rc = demo.main(["--out", str(tmp_path / "d"), f"--targets={many}", "--search", "enumerate"])
    one_line_error(capsys, rc, "at most 5 targets")
    rc = demo.main(["--out", str(tmp_path / "d2"), "--targets", "17"])
    one_line_error(capsys, rc, "1..16 place settings")


def test_view_rejects_a_bad_target(capsys):
    rc = view.main(["--target", "abc", "--no_wait"])
    one_line_error(capsys, rc, "--target")


def test_planner_caps_the_plan_count():
    from grop_drake.feasibility.image_geometry import TopDownImageGeometry
    from grop_drake.planning.config import PlannerConfig
    from grop_drake.planning.evaluators import UniformEvaluator
    from grop_drake.planning.grop import Grop
    from grop_drake.task_planning import TaskDescription, TaskDescriptionError

    grop = Grop(UniformEvaluator(1.0, TopDownImageGeometry()),
                config=PlannerConfig(max_plans=10))
    with pytest.raises(TaskDescriptionError, match="more than 10 satisficing plans"):
        grop.plan(TaskDescription.for_targets(("t1", "t2", "t3")), None)


# ---------------------------------------------------------------- output folders
def test_non_empty_out_is_never_used_silently(capsys, tmp_path):
    out = tmp_path / "ds"
    assert collect_cli.main(["--out", str(out), *TINY_COLLECT]) == 0
    capsys.readouterr()
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    one_line_error(capsys, collect_cli.main(["--out", str(out), *TINY_COLLECT]),
                   "--resume", "--overwrite")
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert collect_cli.main(["--out", str(out), *TINY_COLLECT, "--resume"]) == 0
    assert collect_cli.main(["--out", str(out), *TINY_COLLECT, "--overwrite"]) == 0
    assert len(load_dataset(out)) == 3
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    capsys.readouterr()
    one_line_error(capsys, collect_cli.main(["--out", str(foreign), *TINY_COLLECT,
                                             "--overwrite"]), "not created by grop_drake")
    assert (foreign / "notes.txt").read_text() == "mine"


def test_collect_overwrite_checks_before_it_deletes(capsys, tmp_path):
    """Before: --overwrite deleted the shards and the manifest, *then* refused because of the
    user's README.txt, and deleted a user's own *.npz that the manifest never listed."""
    out = tmp_path / "ds"
    assert collect_cli.main(["--out", str(out), *TINY_COLLECT]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    for name in ("README.txt", "mine.npz"):
        (out / name).write_text("mine")
        capsys.readouterr()
        one_line_error(capsys, collect_cli.main(["--out", str(out), *TINY_COLLECT,
                                                 "--overwrite"]), "did not write", name)
        assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == {
            **before, name: b"mine"}
        (out / name).unlink()
    assert len(load_dataset(out)) == 3


@pytest.mark.parametrize("kind", ["file", "devnull", "dangling"])
def test_collect_out_that_is_not_a_folder(capsys, tmp_path, kind):
    out = {"file": tmp_path / "f", "devnull": "/dev/null", "dangling": tmp_path / "d"}[kind]
    if kind == "file":
        out.write_text("x")
    elif kind == "dangling":
        out.symlink_to(tmp_path / "nowhere")
    one_line_error(capsys, collect_cli.main(["--out", str(out), *TINY_COLLECT]))


def test_a_bad_checkpoint_does_not_claim_the_folder(capsys, tmp_path, tiny_checkpoint):
    out = tmp_path / "run"
    base = ["--out", str(out), "--num_tasks", "3", "--num_envs", "1", "--trials", "1",
            "--methods", "grop,petlon", "--executor", "serial", "--quiet"]
    one_line_error(capsys, fig3_methods.main([*base, "--checkpoint", str(tmp_path / "no.pt")]),
                   "checkpoint not found")
    assert not out.exists()
    # The corrected command is not refused as "another run".
    assert fig3_methods.main([*base, "--checkpoint", str(tiny_checkpoint)]) == 0


def test_a_second_writer_is_refused(tmp_path):
    from grop_drake.fileio import FolderLock, FolderLockedError

    with FolderLock(tmp_path / "x"), pytest.raises(FolderLockedError, match="in use"):
        FolderLock(tmp_path / "x").__enter__()
    with ResultStore(tmp_path / "r", {"a": 1}), pytest.raises(StudyError, match="in use"):
        ResultStore(tmp_path / "r", {"a": 1}, "resume").open()


def test_a_garbage_line_in_records_is_named_not_truncated(tmp_path):
    with ResultStore(tmp_path / "r", {"a": 1}) as store:
        for k in range(4):
            store.append(f"k{k}", {"v": k})
    path = tmp_path / "r" / "records.jsonl"
    lines = path.read_bytes().splitlines(keepends=True)
    damaged = b"".join([lines[0], b"{not json\n", *lines[2:]])
    path.write_bytes(damaged)
    with pytest.raises(StudyError, match="line 2 is corrupt"):
        ResultStore(tmp_path / "r", {"a": 1}, "resume").open()
    assert path.read_bytes() == damaged  # nothing was truncated
    # A torn *last* line (a killed run) is dropped and recomputed.
    path.write_bytes(b"".join(lines[:3]) + lines[3][:9])
    with ResultStore(tmp_path / "r", {"a": 1}, "resume") as store:
        assert len(store) == 3


def test_results_are_strict_json(tmp_path):
    with ResultStore(tmp_path / "r", {"a": 1}) as store, pytest.raises(ValueError):
        store.append("x", {"v": math.inf})


def test_save_static_html_leaves_no_temporary_file(tmp_path):
    from grop_drake.visualization.replay import save_static_html

    class Html:
        def StaticHtml(self):  # noqa: N802 - Meshcat's API
            return "<html></html>"

    target = tmp_path / "out.html"
    target.mkdir()  # os.replace onto a folder fails
    with pytest.raises(OSError):
        save_static_html(Html(), target)
    assert [p.name for p in tmp_path.iterdir()] == ["out.html"]
    assert save_static_html(Html(), tmp_path / "ok.html").read_text() == "<html></html>"


# ---------------------------------------------------------------- data and checkpoints
@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory):
    from grop_drake.learning.synthetic import SyntheticConfig, make_synthetic_dataset

    return make_synthetic_dataset(tmp_path_factory.mktemp("syn") / "d",
                                  SyntheticConfig(num_envs=4, tasks_per_env=2, trials=3))


def test_a_swapped_shard_or_edited_manifest_is_never_trained_on(small_dataset, tmp_path,
                                                                capsys):
    swapped = tmp_path / "swapped"
    shutil.copytree(small_dataset, swapped)
    a, b = load_dataset(swapped).shard_paths[:2]
    b.write_bytes(a.read_bytes())
    edited = tmp_path / "edited"
    shutil.copytree(small_dataset, edited)
    manifest = json.loads((edited / "manifest.json").read_text())
    manifest["params"]["trials"] = 50
    (edited / "manifest.json").write_text(json.dumps(manifest))
    for data, fragment in ((swapped, "sha256 mismatch"), (edited, "disagrees")):
        run = tmp_path / f"run_{data.name}"
        rc = train_fcn.main(["--data", str(data), "--out", str(run), "--epochs", "1",
                             "--quiet"])
        one_line_error(capsys, rc, fragment)
        assert not (run / "model.pt").exists()


def test_training_refuses_an_empty_validation_split(tmp_path, capsys):
    from grop_drake.learning.synthetic import SyntheticConfig, make_synthetic_dataset

    two = make_synthetic_dataset(tmp_path / "two", SyntheticConfig(num_envs=2, tasks_per_env=2))
    rc = train_fcn.main(["--data", str(two), "--out", str(tmp_path / "run"), "--quiet"])
    one_line_error(capsys, rc, "validation split is empty")


def test_missing_dataset(capsys, tmp_path):
    rc = train_fcn.main(["--data", str(tmp_path / "nonexist"), "--out", str(tmp_path / "r")])
    one_line_error(capsys, rc, "no such dataset")
    rc = evaluate_fcn.main(["--checkpoint", str(tmp_path / "no.pt"), "--data", str(tmp_path),
                            "--out", str(tmp_path / "e")])
    one_line_error(capsys, rc, "checkpoint not found")


def test_checkpoint_sizes_are_bounded_before_allocation(tiny_checkpoint, tmp_path):
    import torch

    payload = torch.load(tiny_checkpoint, weights_only=True)
    huge = {**payload, "model_config": {**payload["model_config"], "width": 10 ** 6}}
    torch.save(huge, tmp_path / "huge.pt")
    start = time.perf_counter()
    with pytest.raises(CheckpointError, match="width"):
        load_checkpoint(tmp_path / "huge.pt")
    assert time.perf_counter() - start < 5


def test_a_checkpoint_without_geometry_is_not_trusted(tiny_checkpoint, tmp_path):
    import torch

    from grop_drake.feasibility.image_geometry import TopDownImageGeometry

    payload = torch.load(tiny_checkpoint, weights_only=True)
    torch.save({**payload, "image_geometry": None}, tmp_path / "nogeo.pt")
    with pytest.raises(CheckpointError, match="records no image geometry"):
        CheckpointRef.from_path(tmp_path / "nogeo.pt").load(TopDownImageGeometry())


def test_a_changed_checkpoint_is_refused(tiny_checkpoint, tmp_path):
    copy = tmp_path / "c.pt"
    shutil.copy(tiny_checkpoint, copy)
    ref = CheckpointRef.from_path(copy)
    copy.write_bytes(copy.read_bytes() + b"x")
    with pytest.raises(CheckpointError):
        ref.load()


def test_datasets_are_verified_by_every_reader(small_dataset, tmp_path):
    bad = tmp_path / "bad"
    shutil.copytree(small_dataset, bad)
    shard = load_dataset(bad).shard_paths[-1]
    shard.write_bytes(shard.read_bytes()[:-10])
    with pytest.raises(DatasetError, match=shard.name):
        load_dataset(bad)


@pytest.mark.parametrize("content, fragment", [
    ('{"foo": 1}', "not the results of an experiment"),
    ("[1, 2, 3]", "'list'"),
    ('{"experiment": "fig3", "by_method": NaN}', "NaN"),
    ('{"experiment": "fig3", ', "unreadable"),
])
def test_report_refuses_what_no_experiment_wrote(content, fragment, capsys, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "results.json").write_text(content)
    out = tmp_path / "docs" / "results.md"
    rc = report.main(["--runs", str(run), "--out", str(out)])
    one_line_error(capsys, rc, fragment)
    assert not out.parent.exists()  # nothing claimed, no figures folder


def test_a_second_demo_into_one_folder_is_refused(capsys, tmp_path):
    out = tmp_path / "demo"
    with FolderLock(out):  # a first demo, still running
        rc = demo.main(["--out", str(out), "--no_html"])
        one_line_error(capsys, rc, "in use")
    assert not out.exists()  # nothing of either run is left

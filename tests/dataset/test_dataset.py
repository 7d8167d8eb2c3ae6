"""Tests of dataset collection and storage (grop_drake.dataset, experiments.collect_dataset)."""

import dataclasses
import errno
import json
import os
import shutil
import subprocess
import sys
import time
from concurrent import futures
from pathlib import Path

import numpy as np
import pytest

from experiments import collect_dataset as collect_cli
from experiments import show_dataset
from grop_drake.dataset import SHARD_KEYS, DatasetError, load_dataset, read_shard, shard_name
from grop_drake.dataset.collect import (
    CollectionError,
    CollectParams,
    collect_dataset,
    dataset_environment,
    dataset_target,
    environment_seed,
    prepare_collection,
    subcell_shift,
    task_seed_key,
)
from grop_drake.dataset.store import encode_shard
from grop_drake.feasibility.image_geometry import LabelGrid, geometry_from_scenario
from grop_drake.fileio import OWNER_MARKER
from grop_drake.parallel import make_executor
from grop_drake.station import make_judge
from grop_drake.studies.judges import judge_disagreement
from grop_drake.trials.judge import KINEMATIC
from grop_drake.trials.monte_carlo import ground_truth_heatmap
from grop_drake.trials.trial import FailureReason, TrialWorld, facing_heading, run_trial
from grop_drake.world.scenario import ScenarioError
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import Environment

REPO = Path(__file__).resolve().parents[2]
# Coarse cells so that a 6x2 grid reaches from the table to open floor (mixed outcomes).
SCENARIO_TEXT = "{label_grid: {pitch_across: 0.5, pitch_along: 0.6}}"
PARAMS = CollectParams(num_envs=2, tasks_per_env=2, grid=(6, 2), trials=2, seed=3)
CLI = ["--num_envs", "2", "--tasks_per_env", "2", "--grid", "6x2", "--trials", "2", "--seed",
       "3", "--scenario_text", SCENARIO_TEXT, "--quiet"]


@pytest.fixture(scope="module")
def scenario():
    return LoadScenario(scenario_text=SCENARIO_TEXT)


@pytest.fixture(scope="module")
def reference(tmp_path_factory, scenario):
    """An uninterrupted serial collection, the bytes every other run must reproduce."""
    out = tmp_path_factory.mktemp("reference") / "ds"
    summary = collect_dataset(out, scenario, PARAMS)
    assert summary.tasks == 4 and summary.computed_tasks == 4
    return out


def shard_bytes(directory) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(Path(directory).glob("task_*.npz"))}


def stable_manifest(directory) -> dict:
    manifest = json.loads((Path(directory) / "manifest.json").read_text())
    manifest.pop("created")
    return manifest


def assert_same_dataset(a, b):
    assert shard_bytes(a) == shard_bytes(b)
    assert stable_manifest(a) == stable_manifest(b)
    assert sorted(os.listdir(a)) == sorted(os.listdir(b))


# --- seeds and the shard format ---------------------------------------------------------------

def test_seeds_derive_from_indices_only(scenario):
    """Seeds, environments and targets are functions of (root seed, indices) alone: a fresh
    interpreter gives the same values, the order of the calls does not matter, and different
    indices give different values."""
    keys = [(s, e) for s in range(3) for e in range(5)]
    seeds = {k: environment_seed(*k) for k in keys}
    assert len(set(seeds.values())) == 15
    assert all(0 <= v < 2**32 for v in seeds.values())
    assert {k: environment_seed(*k) for k in reversed(keys)} == seeds
    env = dataset_environment(scenario, 3, 1)
    t0, t1 = dataset_target(scenario, env, 3, 1, 0), dataset_target(scenario, env, 3, 1, 1)
    dataset_environment(scenario, 3, 2)  # unrelated calls in between change nothing
    assert np.array_equal(dataset_target(scenario, env, 3, 1, 0), t0)
    assert not np.allclose(t0, t1)
    assert env.table.contains_xy(t0) and env.table.contains_xy(t1)
    assert dataset_environment(scenario, 3, 1).to_json() == env.to_json()
    assert dataset_environment(scenario, 3, 2).to_json() != env.to_json()
    assert task_seed_key(3, 1, 0) == (3, 1, 0)
    code = ("import json, sys; from grop_drake.dataset.collect import dataset_environment, "
            "dataset_target, environment_seed; "
            "from grop_drake.world.scenario_io import LoadScenario; "
            "sc = LoadScenario(scenario_text=sys.argv[1]); env = dataset_environment(sc, 3, 1); "
            "print(json.dumps({'seeds': [environment_seed(s, e) for s in range(3) "
            "for e in range(5)], 'env': env.to_json(), "
            "'target': dataset_target(sc, env, 3, 1, 0).tolist()}))")
    out = subprocess.run([sys.executable, "-c", code, SCENARIO_TEXT], capture_output=True,
                         text=True, check=True, cwd=REPO).stdout
    fresh = json.loads(out.strip().splitlines()[-1])
    assert fresh["seeds"] == [seeds[k] for k in keys]
    assert fresh["env"] == env.to_json()
    assert fresh["target"] == t0.tolist()


def test_shard_keys_dtypes_and_contents(reference, scenario):
    ds = load_dataset(reference)
    assert len(ds) == 4 and ds.complete
    assert ds.env_indices.tolist() == [0, 0, 1, 1]
    image_geometry, _ = geometry_from_scenario(scenario)
    grid = LabelGrid(2, 6, scenario.label_grid.pitch_along, scenario.label_grid.pitch_across)
    reasons = set()
    for task in ds.tasks():
        assert list(task) == list(SHARD_KEYS)
        assert task["image"].shape == (32, 64, 3) and task["image"].dtype == np.uint8
        assert task["label"].dtype == np.float32 and task["label"].shape == (2, 6)
        np.testing.assert_array_equal(task["label"], task["successes"] / np.float32(2))
        np.testing.assert_array_equal(task["successes"], task["trial_success"].sum(-1))
        np.testing.assert_allclose(task["label_uv"], grid.cell_uv(image_geometry), atol=1e-5)
        np.testing.assert_allclose(task["cell_xy"], grid.cell_positions(task["target"]),
                                   atol=1e-6)
        assert task["seed_key"].tolist() == [3, int(task["env_index"]), int(task["task_index"])]
        assert task["environment_json"].dtype.kind == "U" and task["environment_json"].ndim == 0
        env = Environment.from_dict(json.loads(str(task["environment_json"])))
        assert env == dataset_environment(scenario, 3, int(task["env_index"]))
        reasons |= set(task["trial_reason"].ravel().tolist())
    assert len(reasons) >= 2  # The config is not trivially all-blocked.


def test_stored_trials_replay_with_their_seeds(reference, scenario):
    task = load_dataset(reference).task(2)
    env = Environment.from_dict(json.loads(str(task["environment_json"])))
    world = TrialWorld(scenario, env)
    y = task["target"]
    for r, c, k in [(0, 0, 0), (1, 3, 1), (0, 5, 1)]:
        xy = LabelGrid(2, 6, 0.6, 0.5).cell_positions(y)[r, c]
        np.testing.assert_allclose(xy, task["cell_xy"][r, c], atol=1e-6)
        goal = np.array([xy[0], xy[1], facing_heading(xy, y)])
        o = run_trial(world, y, goal, (*task["seed_key"].tolist(), r, c, k))
        assert o.success == task["trial_success"][r, c, k]
        assert int(o.reason) == task["trial_reason"][r, c, k]
        np.testing.assert_allclose(o.landed, task["trial_landed"][r, c, k], atol=1e-6)


def test_subcell_shift_moves_only_the_cells(reference, scenario, tmp_path):
    """--subcell_shift translates each task's grid by its own draw (within half a cell) and
    changes nothing else: the same environments, targets and images; the trials ran at the
    shifted cells with the stored seeds; the manifest says so, and the two never mix."""
    from grop_drake.learning.data import grid_shifts, infer_geometry

    out = tmp_path / "shifted"
    shifted_params = CollectParams(**{**PARAMS.__dict__, "subcell_shift": True})
    collect_dataset(out, scenario, shifted_params)
    grid = LabelGrid(2, 6, 0.6, 0.5)
    image_geometry, _ = geometry_from_scenario(scenario)
    plain, moved = load_dataset(reference), load_dataset(out)
    assert "subcell_shift" not in plain.params and moved.params["subcell_shift"] is True
    shifts = []
    for a, b in zip(plain.tasks(), moved.tasks(), strict=True):
        for key in ("image", "target", "environment_json", "seed_key"):
            np.testing.assert_array_equal(a[key], b[key])
        shift = subcell_shift(3, int(b["env_index"]), int(b["task_index"]), grid)
        assert np.all(np.abs(shift) <= [0.3, 0.25])
        np.testing.assert_allclose(b["cell_xy"], a["cell_xy"] + shift, atol=1e-6)
        np.testing.assert_allclose(b["label_uv"], grid.cell_uv(image_geometry, shift),
                                   atol=1e-5)
        shifts.append(shift)
    assert len({tuple(np.round(s, 6)) for s in shifts}) == 4  # one draw per task
    task = moved.task(2)
    world = TrialWorld(scenario, Environment.from_dict(json.loads(str(task["environment_json"]))))
    y = task["target"]
    for r, c, k in [(0, 0, 0), (1, 3, 1), (0, 5, 1)]:
        xy = task["cell_xy"][r, c].astype(float)
        goal = np.array([xy[0], xy[1], facing_heading(xy, y)])
        np.testing.assert_allclose(goal[2], task["goal_theta"][r, c], atol=1e-5)
        o = run_trial(world, y, goal, (*task["seed_key"].tolist(), r, c, k))
        assert o.success == task["trial_success"][r, c, k]
        assert int(o.reason) == task["trial_reason"][r, c, k]
        np.testing.assert_allclose(o.landed, task["trial_landed"][r, c, k], atol=1e-6)
    # Training reads the same geometry from both, and recovers the shifts.
    arrays = moved.stacked()
    assert infer_geometry(arrays) == infer_geometry(plain.stacked()) == (image_geometry, grid)
    np.testing.assert_allclose(grid_shifts(arrays, image_geometry, grid), shifts, atol=1e-5)
    np.testing.assert_allclose(grid_shifts(plain.stacked(), image_geometry, grid), 0,
                               atol=1e-6)
    with pytest.raises(DatasetError, match="other params"):
        prepare_collection(out, scenario, PARAMS, "resume")
    with pytest.raises(DatasetError, match="other params"):
        prepare_collection(reference, scenario, shifted_params, "resume")


def test_encoding_is_deterministic_and_strict(reference):
    arrays = read_shard(reference / shard_name(0, 0))
    data = encode_shard(arrays)
    assert data == encode_shard(dict(reversed(list(arrays.items()))))
    assert data == (reference / shard_name(0, 0)).read_bytes()
    with pytest.raises(DatasetError, match="missing"):
        encode_shard({k: v for k, v in arrays.items() if k != "label"})
    with pytest.raises(DatasetError, match="unexpected"):
        encode_shard({**arrays, "extra": np.zeros(1)})
    with pytest.raises(DatasetError, match="shape"):
        encode_shard({**arrays, "label_uv": np.zeros((3, 3, 2))})


# --- validation of damaged datasets -----------------------------------------------------------

def test_load_dataset_names_the_damaged_file(reference, tmp_path):
    bad = tmp_path / "ds"
    shutil.copytree(reference, bad)
    shard = bad / shard_name(1, 0)
    shard.write_bytes(shard.read_bytes()[:-100])
    with pytest.raises(DatasetError, match=r"task_001_000\.npz.*truncated"):
        load_dataset(bad)
    with pytest.raises(DatasetError, match=r"task_001_000\.npz"):
        read_shard(shard)
    shutil.copy(reference / shard.name, shard)
    data = bytearray(shard.read_bytes())
    data[-200] ^= 1
    shard.write_bytes(bytes(data))
    with pytest.raises(DatasetError, match=r"task_001_000\.npz.*sha256"):
        load_dataset(bad)
    shard.unlink()
    with pytest.raises(DatasetError, match=r"task_001_000\.npz.*missing"):
        load_dataset(bad)
    (bad / "manifest.json").write_text('{"format": "grop_drake.dataset/1", "shards": [')
    with pytest.raises(DatasetError, match=r"manifest\.json.*corrupt"):
        load_dataset(bad)
    with pytest.raises(DatasetError, match=r"manifest\.json"):
        load_dataset(tmp_path / "nowhere")


# --- parallel runs give the same bytes ----------------------------------------------------

@pytest.mark.parametrize("kind, workers", [pytest.param("process", 1, marks=pytest.mark.slow),
                                           pytest.param("process", 2, marks=pytest.mark.slow),
                                           pytest.param("dask", 2, marks=pytest.mark.slow)])
def test_executors_give_byte_identical_datasets(reference, scenario, tmp_path, kind, workers):
    out = tmp_path / "ds"
    with make_executor(kind, workers) as executor:
        summary = collect_dataset(out, scenario, PARAMS, executor, lanes=workers)
    assert summary.computed_trials == 4 * 6 * 2 * 2
    assert len(summary.peak_worker_rss_mib) <= workers
    assert_same_dataset(out, reference)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["process", "dask"])
def test_physics_labels_are_the_same_bytes_on_any_executor(scenario, tmp_path, kind):
    """Physics work units on the process pool and on Dask (a LocalCluster) give the serial
    run's bytes; a killed run (here: one shard removed) resumes to them."""
    params = dataclasses.replace(PARAMS, num_envs=1, judge=make_judge("both"))
    serial = tmp_path / "serial"
    collect_dataset(serial, scenario, params)
    out = tmp_path / kind
    with make_executor(kind, 2) as executor:
        collect_dataset(out, scenario, params, executor, lanes=2)
    assert_same_dataset(out, serial)
    os.unlink(out / shard_name(0, 1))
    with make_executor(kind, 2) as executor:
        summary = collect_dataset(out, scenario, params, executor, lanes=2, mode="resume")
    assert summary.computed_tasks == 1
    assert shard_bytes(out) == shard_bytes(serial)


@pytest.mark.slow
def test_physics_labels_through_an_external_dask_scheduler(scenario, tmp_path):
    """A scheduler and a worker started as processes of their own (as on a cluster, reached by
    address) give the serial run's bytes."""
    params = dataclasses.replace(PARAMS, num_envs=1, judge=make_judge("both"))
    serial = tmp_path / "serial"
    collect_dataset(serial, scenario, params)
    address_file = tmp_path / "scheduler.json"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    scheduler = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
         "--port", "0", "--no-dashboard", "--scheduler-file", str(address_file)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    worker = None
    try:
        deadline = time.monotonic() + 60
        while not address_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(address_file.read_text())["address"]
        worker = subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "1",
             "--nthreads", "1", "--no-dashboard"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        from distributed import Client  # the test extra's; dask is an optional dependency

        with Client(address, timeout=60) as client:
            client.wait_for_workers(1, timeout=60)
        out = tmp_path / "external"
        with make_executor("dask", 1, address) as executor:
            collect_dataset(out, scenario, params, executor, lanes=1)
        assert_same_dataset(out, serial)
    finally:
        for process in (worker, scheduler):
            if process is not None:
                process.terminate()
                process.wait(timeout=30)


# --- resuming ---------------------------------------------------------------------------

def test_resume_redoes_damaged_and_unlisted_shards(reference, scenario, tmp_path):
    out = tmp_path / "ds"
    shutil.copytree(reference, out)
    truncated = out / shard_name(0, 1)
    truncated.write_bytes(truncated.read_bytes()[:500])
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["shards"] = [e for e in manifest["shards"] if e["file"] != shard_name(1, 1)]
    (out / "manifest.json").write_text(json.dumps(manifest))
    (out / shard_name(1, 0)).unlink()
    (out / ".task_001_001.npz.abc.tmp").write_bytes(b"partial")
    plan = prepare_collection(out, scenario, PARAMS, "resume")
    assert sorted((u.env_index, u.task_index) for u in plan.pending) == [(0, 1), (1, 0), (1, 1)]
    summary = collect_dataset(out, scenario, PARAMS, mode="resume")
    assert summary.computed_tasks == 3 and summary.tasks == 4
    assert_same_dataset(out, reference)
    again = collect_dataset(out, scenario, PARAMS, mode="resume")
    assert again.computed_tasks == 0
    assert_same_dataset(out, reference)


@pytest.mark.slow
def test_killed_run_resumes_to_identical_bytes(reference, scenario, tmp_path):
    out = tmp_path / "ds"
    cmd = [sys.executable, "-m", "experiments.collect_dataset", "--out", str(out),
           "--executor", "serial", *CLI]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                if json.loads((out / "manifest.json").read_text())["shards"]:
                    break
            except (OSError, ValueError):
                pass
            time.sleep(0.01)
    finally:
        proc.kill()
        proc.wait()
    partial = load_dataset(out)  # A killed run leaves a consistent dataset.
    assert 1 <= len(partial) < 4
    assert collect_cli.main(["--out", str(out), "--executor", "serial", *CLI, "--resume"]) == 0
    assert_same_dataset(out, reference)


class _KillSecondCall(futures.Executor):
    """Forwards calls to a pool but makes the second one kill its worker process."""

    def __init__(self, inner):
        self.inner = inner
        self.calls = 0

    def submit(self, fn, /, *args, **kwargs):
        self.calls += 1
        if self.calls == 2:
            return self.inner.submit(os._exit, 3)
        return self.inner.submit(fn, *args, **kwargs)


@pytest.mark.slow
def test_killed_worker_keeps_finished_shards(reference, scenario, tmp_path):
    out = tmp_path / "ds"
    with pytest.raises(CollectionError, match="rerun the same command with --resume"), \
            make_executor("process", 1) as pool:
        collect_dataset(out, scenario, PARAMS, _KillSecondCall(pool), lanes=1)
    assert len(load_dataset(out)) == 1
    collect_dataset(out, scenario, PARAMS, mode="resume")
    assert_same_dataset(out, reference)


def test_disk_full_removes_temporary_and_keeps_earlier_shards(reference, scenario, tmp_path,
                                                              monkeypatch):
    out = tmp_path / "ds"
    real_fsync = os.fsync

    def fsync(fd):
        if shard_name(1, 0) in os.readlink(f"/proc/self/fd/{fd}"):
            raise OSError(errno.ENOSPC, "No space left on device")
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    with pytest.raises(CollectionError, match="No space left.*2 shards.*intact.*resume"):
        collect_dataset(out, scenario, PARAMS)
    assert sorted(os.listdir(out)) == [OWNER_MARKER, "manifest.json", shard_name(0, 0),
                                       shard_name(0, 1)]  # the lock went with the run
    assert len(load_dataset(out)) == 2
    monkeypatch.setattr(os, "fsync", real_fsync)
    collect_dataset(out, scenario, PARAMS, mode="resume")
    assert_same_dataset(out, reference)


# --- refusing bad input ---------------------------------------------------------------------

def test_other_dataset_in_out_dir_is_refused_and_untouched(reference, scenario, tmp_path,
                                                          capsys):
    out = tmp_path / "ds"
    shutil.copytree(reference, out)
    before = shard_bytes(out), (out / "manifest.json").read_bytes()
    other = CollectParams(num_envs=2, tasks_per_env=2, grid=(6, 2), trials=3, seed=3)
    with pytest.raises(DatasetError, match="--resume"):
        prepare_collection(out, scenario, other)
    with pytest.raises(DatasetError, match="other params.*trials"):
        prepare_collection(out, scenario, other, "resume")
    with pytest.raises(DatasetError, match="another scenario"):
        prepare_collection(out, LoadScenario(), PARAMS, "resume")
    default_scenario = [a for a in CLI if a not in ("--scenario_text", SCENARIO_TEXT)]
    assert collect_cli.main(["--out", str(out), *default_scenario, "--resume"]) == 2
    assert "another scenario" in capsys.readouterr().err
    assert (shard_bytes(out), (out / "manifest.json").read_bytes()) == before
    stranger = tmp_path / "notes"
    stranger.mkdir()
    (stranger / "thesis.tex").write_text("x")
    with pytest.raises(DatasetError, match="not empty"):
        prepare_collection(stranger, scenario, PARAMS)


def test_physics_labels_name_their_judge_and_keep_the_kinematic_verdict(reference, scenario,
                                                                       tmp_path):
    params = dataclasses.replace(PARAMS, num_envs=1, judge=make_judge("both"))
    out = tmp_path / "physics"
    summary = collect_dataset(out, scenario, params)
    assert summary.tasks == 2
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["params"]["judge"] == "both"
    assert manifest["params"]["physics_mode"] == "unload_only"
    assert json.loads((reference / "manifest.json").read_text())["params"]["judge"] == "kinematic"
    for name in ("task_000_000.npz", "task_000_001.npz"):
        physics, kinematic = read_shard(out / name), read_shard(reference / name)
        # The same attempts: the kinematic verdict is the kinematic dataset's label.
        np.testing.assert_array_equal(physics["trial_kinematic_success"],
                                      kinematic["trial_success"])
        assert "trial_kinematic_success" not in kinematic
        assert not np.any(physics["trial_success"] & ~kinematic["trial_success"])
    # Where they disagree (experiments.judge_agreement): counts that add up.
    r = judge_disagreement(load_dataset(out))
    shards = [read_shard(out / n) for n in ("task_000_000.npz", "task_000_001.npz")]
    assert r["kinematic_successes"] == sum(int(a["trial_kinematic_success"].sum())
                                           for a in shards)
    assert r["physics_successes"] == sum(int(a["trial_success"].sum()) for a in shards)
    assert r["physics_only_successes"] == 0 and r["trials"] == 2 * 12 * 2
    for key in ("by_table_distance", "by_chair_distance"):
        assert sum(b["kinematic_successes"] for b in r[key]) == r["kinematic_successes"]
    assert np.sum(r["cells"]["physics_failures"]) == (r["kinematic_successes"]
                                                      - r["physics_successes"])
    with pytest.raises(DatasetError, match="--judge both"):
        judge_disagreement(load_dataset(reference))
    # A folder of one judge never resumes as another.
    with pytest.raises(DatasetError, match="other params.*judge"):
        prepare_collection(out, scenario, dataclasses.replace(params, judge=KINEMATIC), "resume")
    # A manifest written before judges were recorded reads as the kinematic model's.
    legacy = tmp_path / "legacy"
    shutil.copytree(reference, legacy)
    m = json.loads((legacy / "manifest.json").read_text())
    del m["params"]["judge"]
    (legacy / "manifest.json").write_text(json.dumps(m))
    assert prepare_collection(legacy, scenario, PARAMS, "resume").pending == []


@pytest.mark.parametrize("argv, message", [
    (["--trials", "0"], "must be >= 1"),
    (["--trials", "-3"], "must be >= 1"),
    (["--grid", "0x4"], "grid"),
    (["--grid", "24by8"], "COLSxROWS"),
    (["--num_envs", "0"], "must be >= 1"),
    (["--seed", "-1"], "must be >= 0"),
])
def test_cli_rejects_bad_numbers(tmp_path, capsys, argv, message):
    with pytest.raises(SystemExit) as e:
        collect_cli.main(["--out", str(tmp_path / "ds"), *argv])
    assert e.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "ds").exists()


def test_cli_rejects_unknown_scenario(tmp_path, capsys):
    assert collect_cli.main(["--out", str(tmp_path / "ds"), "--scenario_name",
                                 "no_such_scenario"]) == 2
    assert "no_such_scenario" in capsys.readouterr().err
    with pytest.raises(ScenarioError):
        LoadScenario(scenario_name="no_such_scenario")
    with pytest.raises(ValueError, match="trials"):
        CollectParams(trials=0).validate()


def test_cli_json_summary(reference, tmp_path, capsys):
    out = tmp_path / "ds"
    shutil.copytree(reference, out)
    assert collect_cli.main(["--out", str(out), *CLI, "--json", "--resume"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert {"tasks", "trials", "wall_s", "trials_per_s", "mean_label",
            "failure_reasons"} <= set(summary)
    assert summary["tasks"] == 4 and summary["trials"] == 96
    assert set(summary["failure_reasons"]) == {r.name for r in FailureReason}
    assert sum(summary["failure_reasons"].values()) == 96


# --- ground truth ---------------------------------------------------------------------------

def test_ground_truth_uses_the_dataset_machinery(reference, scenario):
    task = load_dataset(reference).task(1)
    env = Environment.from_dict(json.loads(str(task["environment_json"])))
    grid = LabelGrid(2, 6, 0.6, 0.5)
    key = tuple(task["seed_key"].tolist())
    same = ground_truth_heatmap(scenario, env, task["target"], 2, grid, seed=key)
    np.testing.assert_array_equal(same.trial_reason, task["trial_reason"])
    np.testing.assert_array_equal(same.label, task["label"])
    more = ground_truth_heatmap(scenario, env, task["target"], 5, grid, seed=key)
    np.testing.assert_array_equal(more.trial_reason[..., :2], task["trial_reason"])
    with make_executor("serial") as ex:
        rows = ground_truth_heatmap(scenario, env, task["target"], 5, grid, seed=key,
                                  executor=ex, lanes=2)
    np.testing.assert_array_equal(rows.trial_landed, more.trial_landed)
    fine = ground_truth_heatmap(scenario, env, task["target"][:2], 1,
                              LabelGrid(3, 12, 0.3, 0.25), seed=(9,))
    assert fine.label.shape == (3, 12) and fine.trials == 1


def test_show_dataset_draws_a_png(reference, tmp_path):
    png = tmp_path / "fig" / "ds.png"
    assert show_dataset.main([str(reference), "--out", str(png), "--count", "3"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

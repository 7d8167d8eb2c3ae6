"""Tests of grop_drake.learning: data, models, training, checkpoints, evaluation, CLIs."""

from __future__ import annotations

import hashlib
import json
import random
import shutil
import time

import numpy as np
import pytest
import torch

from grop_drake.dataset.store import DatasetError, load_dataset, manifest_digest
from grop_drake.feasibility.heatmap import Heatmap
from grop_drake.feasibility.image_geometry import LabelGrid, TopDownImageGeometry, bilinear_sample
from grop_drake.learning.checkpoint import (
    CheckpointError,
    CheckpointRef,
    load_checkpoint,
    save_checkpoint,
)
from grop_drake.learning.config import ModelConfig, TrainConfig, default_model_config
from grop_drake.learning.data import (
    dense_targets,
    flip_batch,
    grid_shifts,
    infer_geometry,
    sample_at_uv,
    split_by_environment,
)
from grop_drake.learning.evaluate import evaluate, expected_calibration_error
from grop_drake.learning.models import MODELS, build_model, count_parameters
from grop_drake.learning.synthetic import SyntheticConfig, make_synthetic_dataset
from grop_drake.learning.train import torch_determinism, train, training_loss

TINY = ModelConfig(name="fcn_small", width=4)
FAST = TrainConfig(epochs=3, patience=5, seed=0, num_threads=1)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("syn")
    data = make_synthetic_dataset(root / "data", SyntheticConfig(num_envs=6, tasks_per_env=3,
                                                                 trials=5))
    mc = make_synthetic_dataset(root / "mc", SyntheticConfig(num_envs=6, tasks_per_env=3,
                                                             trials=100, label_seed=9))
    return data, mc


@pytest.fixture(scope="module")
def trained(dataset, tmp_path_factory):
    run = tmp_path_factory.mktemp("run")
    return train(dataset[0], run, TINY, FAST, progress=False), run


# ---------------------------------------------------------------------------------- data
def read_shards(data):
    return load_dataset(data).stacked()


def test_synthetic_dataset_reads_through_the_verifying_reader(dataset):
    data, _ = dataset
    ds = load_dataset(data)
    a = ds.stacked()
    assert a["image"].shape == (18, 32, 64, 3) and a["image"].dtype == np.uint8
    assert a["label"].shape == (18, 8, 24) and a["label_uv"].shape == (18, 8, 24, 2)
    np.testing.assert_array_equal(ds.task(3)["label"], a["label"][3])
    # The digest is the sha256 of the manifest's bytes.
    assert ds.digest == manifest_digest(data) == hashlib.sha256(
        (data / "manifest.json").read_bytes()).hexdigest()
    geometry, grid = infer_geometry(a)
    assert geometry == TopDownImageGeometry() and grid == LabelGrid()


def _translated(a: dict, shift: np.ndarray, geometry: TopDownImageGeometry) -> dict:
    """The arrays with sample i's cells moved by shift[i] = [dx, dy] (what subcell_shift
    collects): cell_xy in metres, label_uv in pixels ([u, v] = [dy, dx] / s)."""
    s = geometry.meters_per_pixel
    out = dict(a)
    out["cell_xy"] = (a["cell_xy"] + shift[:, None, None]).astype(np.float32)
    out["label_uv"] = (a["label_uv"] + shift[:, None, None, ::-1] / s).astype(np.float32)
    return out


def test_infer_geometry_takes_one_translation_per_sample_and_nothing_else(dataset):
    a = read_shards(dataset[0])
    geometry, grid = infer_geometry(a)
    half = np.array([grid.pitch_along, grid.pitch_across]) / 2
    shift = np.random.default_rng(0).uniform(-0.95, 0.95, (len(a["label"]), 2)) * half
    moved = _translated(a, shift, geometry)
    assert infer_geometry(moved) == (geometry, grid)
    np.testing.assert_allclose(grid_shifts(moved, geometry, grid), shift, atol=1e-5)
    np.testing.assert_allclose(grid_shifts(a, geometry, grid), 0, atol=1e-6)
    bent = dict(moved, label_uv=moved["label_uv"].copy())
    bent["label_uv"][3, 2, 5, 0] += 0.2  # one cell off its grid
    with pytest.raises(DatasetError, match="regular label grid"):
        infer_geometry(bent)
    with pytest.raises(DatasetError, match="more than half a cell"):
        infer_geometry(_translated(a, np.tile(1.2 * half, (len(a["label"]), 1)), geometry))
    with pytest.raises(DatasetError, match="cell_xy"):
        infer_geometry(dict(moved, cell_xy=a["cell_xy"]))  # the trials ran elsewhere


def test_fea_t_truth_is_read_at_the_shifted_cells():
    """evaluate's truth heatmap of a shifted task is centred on target + shift: the exact
    Eq. 4 expectation over the task's own cells is then sum(l^2) / sum(l) of its labels."""
    from grop_drake.learning.evaluate import _fea_t_table

    geometry, grid = TopDownImageGeometry(), LabelGrid()
    target = np.array([1.0, 2.0, 0.75])
    shift = np.array([0.09, -0.05])
    label = np.random.default_rng(1).uniform(0, 1, grid.shape)
    arrays = {"target": target[None], "env_index": np.array([0]), "task_index": np.array([0]),
              "cell_xy": grid.cell_positions(target, shift)[None],
              "label_uv": grid.cell_uv(geometry, shift)[None],
              # The table's long axis far below: every cell is on the "north" side.
              "environment_json": np.array(['{"table": {"center": [0.0, -10.0]}}'])}
    shifts = grid_shifts(arrays, geometry, grid)
    np.testing.assert_allclose(shifts[0], shift, atol=1e-9)
    dense = np.full((1, geometry.height, geometry.width), 0.5)
    (row,) = _fea_t_table(dense, {"labels": label[None]}, arrays, geometry, grid, shifts, 16, 0,
                          {"labels": np.ones(1, bool)})
    assert row["side"] == "north" and row["num_candidates"] == label.size
    expected = float((label ** 2).sum() / label.sum())
    assert row["fea_t_expected_labels"] == pytest.approx(expected, abs=1e-9)
    (unshifted,) = _fea_t_table(dense, {"labels": label[None]}, arrays, geometry, grid,
                                np.zeros_like(shifts), 16, 0, {"labels": np.ones(1, bool)})
    assert abs(unshifted["fea_t_expected_labels"] - expected) > 1e-3  # the test can fail


def test_dataset_read_errors(dataset, tmp_path):
    data, _ = dataset
    copy = tmp_path / "copy"
    shutil.copytree(data, copy)
    first = load_dataset(copy).shard_paths[0]
    first.write_bytes(first.read_bytes()[:100])
    with pytest.raises(DatasetError, match=first.name):
        load_dataset(copy)
    with pytest.raises(DatasetError, match="manifest"):
        load_dataset(tmp_path)
    with pytest.raises(DatasetError, match="no such dataset"):
        load_dataset(tmp_path / "nope")


def test_split_by_environment():
    env = np.repeat(np.arange(20), 3)
    s = split_by_environment(env, 0.15, 0.15, seed=3)
    sets = [set(s[k]) for k in ("train", "val", "test")]
    assert set().union(*sets) == set(range(20))
    assert sum(len(x) for x in sets) == 20 and len(s["test"]) == 3 and len(s["val"]) == 3
    assert s == split_by_environment(env, 0.15, 0.15, seed=3)
    assert s != split_by_environment(env, 0.15, 0.15, seed=4)
    with pytest.raises(ValueError):
        split_by_environment(np.array([0, 1]), 0.5, 0.5, 0)


def test_sample_at_uv_matches_numpy_bilinear():
    rng = np.random.default_rng(0)
    dense = rng.uniform(size=(2, 1, 32, 64))
    uv = rng.uniform(-2, 66, size=(2, 5, 7, 2))
    uv[..., 1] = rng.uniform(-2, 34, size=(2, 5, 7))
    got = sample_at_uv(torch.tensor(dense), torch.tensor(uv)).numpy()
    for i in range(2):
        np.testing.assert_allclose(got[i], bilinear_sample(dense[i, 0], uv[i]), atol=1e-9)


def test_flip_batch_is_label_consistent(dataset):
    a = read_shards(dataset[0])
    image = torch.from_numpy(a["image"][:4])
    label = torch.from_numpy(a["label"][:4])
    uv = torch.from_numpy(a["label_uv"][:4])
    # A "model" that reads the image: sampling it at the cells must commute with the flip.
    before = sample_at_uv(image[..., :1].permute(0, 3, 1, 2).double(), uv.double())
    for rows, cols in [(torch.tensor([True, False, True, True]), None),
                       (None, torch.tensor([True, True, False, True]))]:
        img2, lab2, uv2 = flip_batch(image, label, uv, rows, cols)
        after = sample_at_uv(img2[..., :1].permute(0, 3, 1, 2).double(), uv2.double())
        mask = rows if rows is not None else cols
        dim = 1 if rows is not None else 2
        for i in range(4):
            exp_lab = label[i].flip(dim - 1) if mask[i] else label[i]
            exp_val = before[i].flip(dim - 1) if mask[i] else before[i]
            torch.testing.assert_close(lab2[i], exp_lab)
            torch.testing.assert_close(after[i], exp_val)
        # The default grid is symmetric: the flipped cells have the original coordinates.
        torch.testing.assert_close(uv2, uv)


def test_dense_targets_match_grid_heatmap(dataset):
    a = read_shards(dataset[0])
    geometry, grid = infer_geometry(a)
    target, inside, footprint = dense_targets(torch.from_numpy(a["label"][:2]),
                                              torch.from_numpy(a["label_uv"][:2]), 32, 64)
    h = Heatmap.from_label_grid(a["label"][0], grid, geometry, a["target"][0])
    expected = h.fea_m(geometry.pixel_centers_world(a["target"][0]))
    ins = inside[0, 0].numpy()
    np.testing.assert_allclose(target[0, 0].numpy()[ins], expected[ins], atol=1e-6)
    assert ins[:, :8].sum() == 0 and ins[:, 8:56].all()  # grid spans u in [8, 56]
    # Cells at v = 2 + 4 r read rows 4r+1, 4r+2; all columns of the grid are read.
    rows_read = footprint[0, 0].numpy().any(1)
    np.testing.assert_array_equal(np.flatnonzero(rows_read),
                                  sorted([4 * r + 1 for r in range(8)] + [4 * r + 2
                                                                          for r in range(8)]))


# -------------------------------------------------------------------------------- models
def test_models_shapes_inputs_and_registry():
    x = torch.randint(0, 256, (2, 32, 64, 3), dtype=torch.uint8)
    configs = [default_model_config("fcn_small"),
               default_model_config("fcn_vgg16", width=4, fc_channels=16),
               default_model_config("fcn_small", width=4, norm="group", coord_channels=False)]
    for cfg in configs:
        torch.manual_seed(0)
        m = build_model(cfg).eval()
        logits = m(x)
        assert logits.shape == (2, 1, 32, 64)
        p = m.predict(x)
        assert p.shape == (2, 1, 32, 64) and float(p.min()) >= 0 and float(p.max()) <= 1
        torch.testing.assert_close(m.predict(x.float()), p)  # float [0, 255] works too
        rgba = torch.cat([x, torch.full((2, 32, 64, 1), 255, dtype=torch.uint8)], -1)
        torch.testing.assert_close(m.predict(rgba), p)  # alpha is dropped
        torch.testing.assert_close(m.predict(x[0].numpy()), p[:1])  # numpy (H, W, 3)
    small = build_model(default_model_config("fcn_small"))
    assert 10_000 <= count_parameters(small) <= 100_000
    vgg = build_model(default_model_config("fcn_vgg16", width=4, fc_channels=8,
                                           input_height=16, input_width=32))
    assert vgg.num_pools == 4 and vgg(torch.zeros(1, 16, 32, 3)).shape == (1, 1, 16, 32)
    assert set(MODELS) == {"fcn_small", "fcn_vgg16"}
    with pytest.raises(KeyError, match="known"):
        build_model(ModelConfig(name="nope"))


def test_fcn_small_inference_time():
    torch.manual_seed(0)
    m = build_model(default_model_config("fcn_small")).eval()
    x = torch.zeros(1, 32, 64, 3, dtype=torch.uint8)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with torch.inference_mode():
            for _ in range(10):
                m(x)
            t0 = time.perf_counter()
            for _ in range(20):
                m(x)
    finally:
        torch.set_num_threads(threads)
    ms = (time.perf_counter() - t0) / 20 * 1e3
    assert ms < 20.0  # ~1.5 ms measured on the dev machine; loose for loaded CI machines


def test_configs_round_trip():
    for cfg in (default_model_config("fcn_vgg16"), TrainConfig(lr=3e-4, max_train_seconds=5)):
        assert type(cfg).from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    with pytest.raises(ValueError, match="unknown keys"):
        TrainConfig.from_dict({"lrr": 1})
    with pytest.raises(ValueError):
        ModelConfig(norm="layer")


def test_training_loss_terms():
    torch.manual_seed(0)
    logits = torch.randn(2, 1, 32, 64, requires_grad=True)
    label = torch.rand(2, 8, 24)
    uv = torch.from_numpy(LabelGrid().cell_uv(TopDownImageGeometry())).float().expand(2, -1, -1,
                                                                                      -1)
    base = training_loss(logits, label, uv)
    full = training_loss(logits, label, uv, dense_weight=0.5, outside_weight=0.1)
    assert float(full.detach()) > float(base.detach()) > 0
    full.backward()
    assert logits.grad[:, :, :, :8].abs().sum() > 0  # the outside prior reaches the border


# ------------------------------------------------------------------------------ training
def test_train_end_to_end_and_deterministic(dataset, trained, tmp_path):
    result, run = trained
    assert (run / "model.pt").is_file() and (run / "learning_curve.png").is_file()
    log = json.loads((run / "train_log.json").read_text())
    split = log["split"]
    assert not set(split["train"]) & set(split["test"])
    assert not set(split["train"]) & set(split["val"])
    assert len(log["history"]) == 3
    assert log["history"][-1]["train_loss"] < log["history"][0]["train_loss"]
    assert log["dataset_manifest_sha256"] == manifest_digest(dataset[0])
    again = train(dataset[0], None, TINY, FAST, progress=False)
    assert again.history == [{**h, "seconds": g["seconds"]} for h, g in
                             zip(result.history, again.history, strict=True)]
    for k, v in result.model.state_dict().items():
        torch.testing.assert_close(again.model.state_dict()[k], v, rtol=0, atol=0)


def test_torch_determinism_restores_state():
    threads, det = torch.get_num_threads(), torch.are_deterministic_algorithms_enabled()
    state = torch.random.get_rng_state()
    with torch_determinism(5, 1):
        assert torch.are_deterministic_algorithms_enabled() and torch.get_num_threads() == 1
        torch.rand(3)
    assert torch.get_num_threads() == threads
    assert torch.are_deterministic_algorithms_enabled() == det
    assert torch.equal(torch.random.get_rng_state(), state)


# --------------------------------------------------------------------------- checkpoints
def test_checkpoint_round_trip(trained, dataset, tmp_path):
    result, run = trained
    model, meta = load_checkpoint(run / "model.pt")
    assert meta["model_config"] == result.model_config
    assert meta["train_config"] == FAST
    assert meta["split"] == result.split
    assert meta["image_geometry"] == TopDownImageGeometry()
    # The scenario the data was collected in is recorded, and a run elsewhere is warned about.
    recorded = load_dataset(dataset[0]).manifest["scenario_sha256"]
    assert meta["scenario_sha256"] == recorded
    ref = CheckpointRef.from_path(run / "model.pt")
    assert ref.scenario_mismatch(recorded) is None
    assert "trained in another scenario" in ref.scenario_mismatch("0" * 64)
    x = torch.randint(0, 256, (1, 32, 64, 3), dtype=torch.uint8)
    torch.testing.assert_close(model.predict(x), result.model.predict(x))
    assert not [p for p in run.iterdir() if ".tmp" in p.name]


def test_checkpoint_errors(trained, tmp_path):
    _, run = trained
    good = (run / "model.pt").read_bytes()
    (tmp_path / "trunc.pt").write_bytes(good[: len(good) // 2])
    with pytest.raises(CheckpointError, match="corrupt, truncated"):
        load_checkpoint(tmp_path / "trunc.pt")
    rng = random.Random(0)
    for _ in range(20):  # garbage of every kind the unpickler might trip over, seeded
        (tmp_path / "junk.pt").write_bytes(rng.randbytes(rng.randint(1, 512)))
        with pytest.raises(CheckpointError, match="junk.pt"):
            load_checkpoint(tmp_path / "junk.pt")
    with pytest.raises(CheckpointError, match="not found"):
        load_checkpoint(tmp_path / "missing.pt")
    payload = torch.load(run / "model.pt", weights_only=True)
    for key in ("state_dict", "model_config"):
        torch.save({k: v for k, v in payload.items() if k != key}, tmp_path / "nokey.pt")
        with pytest.raises(CheckpointError, match=f"missing key '{key}'"):
            load_checkpoint(tmp_path / "nokey.pt")
    torch.save({**payload, "model_config": {**payload["model_config"], "name": "resnet"}},
               tmp_path / "name.pt")
    with pytest.raises(CheckpointError, match="unknown model name 'resnet'"):
        load_checkpoint(tmp_path / "name.pt")
    wide = build_model(ModelConfig(width=8))
    save_checkpoint(tmp_path / "wide.pt", wide, TINY, None, None, {})
    with pytest.raises(CheckpointError, match="shape mismatch"):
        load_checkpoint(tmp_path / "wide.pt")
    state = dict(payload["state_dict"])
    state.pop(next(iter(state)))
    torch.save({**payload, "state_dict": state}, tmp_path / "partial.pt")
    with pytest.raises(CheckpointError, match="missing"):
        load_checkpoint(tmp_path / "partial.pt")


# ---------------------------------------------------------------------------- evaluation
@pytest.fixture
def quick_inference_benchmark(monkeypatch):
    """evaluate() times 2 x 120 forward passes; 2 + 3 are enough where the timing is not what
    is tested (the forward pass costs ~35 ms on a loaded 2-core machine)."""
    from grop_drake.learning import evaluate as module

    original = module.benchmark_inference
    monkeypatch.setattr(module, "benchmark_inference",
                        lambda *a, **k: original(*a, **{**k, "warmup": 2, "runs": 3}))


def _error_relations(m: dict, suffix: str) -> None:
    """Relations every correct MAE / Brier / ECE triple satisfies (errors in [-1, 1]):
    MAE^2 <= Brier <= MAE (Jensen; |e| <= 1) and ECE <= MAE (triangle inequality per bin)."""
    mae, brier, ece = m[f"mae_{suffix}"], m[f"brier_{suffix}"], m[f"ece_{suffix}"]
    assert 0 < mae < 1
    assert mae ** 2 <= brier + 1e-12 and brier <= mae + 1e-12
    assert ece <= mae + 1e-12


def test_evaluate_with_and_without_mc(dataset, trained, tmp_path, quick_inference_benchmark):
    data, mc = dataset
    _, run = trained
    m = evaluate(run / "model.pt", data, tmp_path / "eval", mc_data=mc, n_samples=16,
                 num_examples=2, progress=False)
    assert m["mc_tasks_matched"] == m["num_test_tasks"] > 0
    _error_relations(m, "labels")
    _error_relations(m, "mc")
    split = json.loads((run / "train_log.json").read_text())["split"]
    assert m["test_envs"] == split["test"]
    out = tmp_path / "eval"
    assert json.loads((out / "metrics.json").read_text()) == m
    assert (out / "reliability.png").is_file() and len(list((out / "examples").glob("*.png"))) == 2
    # Fea^t errors: the means of the per-(task, side) rows, recomputed by hand.
    rows = json.loads((out / "fea_t.json").read_text())
    assert {r["side"] for r in rows} == {"south", "north"}
    assert len(rows) == 2 * m["num_test_tasks"]

    def mean_abs(key, truth, side=None):
        v = [abs(r[f"{key}_pred"] - r[f"{key}_{truth}"]) for r in rows
             if side is None or r["side"] == side]
        return sum(v) / len(v)

    assert m["fea_t_mae"] == pytest.approx(mean_abs("fea_t", "labels"), abs=1e-12)
    assert m["fea_t_mae_south"] == pytest.approx(mean_abs("fea_t", "labels", "south"), abs=1e-12)
    assert m["fea_t_mae_north"] == pytest.approx(mean_abs("fea_t", "labels", "north"), abs=1e-12)
    assert m["fea_t_mae_mc"] == pytest.approx(mean_abs("fea_t", "mc"), abs=1e-12)
    assert m["fea_t_expected_mae"] == pytest.approx(mean_abs("fea_t_expected", "labels"),
                                                    abs=1e-12)
    # The reliability bins written out give the ECE against the Monte-Carlo truth.
    rel = json.loads((out / "reliability.json").read_text())
    n = sum(rel["count"])
    ece = sum(c / n * abs(p - t) for c, p, t in zip(rel["count"], rel["mean_pred"],
                                                    rel["mean_true"], strict=True) if c)
    assert m["ece_mc"] == pytest.approx(ece, abs=1e-12)
    m2 = evaluate(run / "model.pt", data, None, progress=False, n_samples=8)
    assert m2["mae_mc"] is None and m2["ece_mc"] is None and "no --mc_data" in m2["mc_note"]
    assert m2["mae_labels"] == m["mae_labels"] and m2["fea_t_mae"] is not None


def test_ece_and_reliability_bins_on_hand_made_bins():
    from grop_drake.learning.evaluate import reliability_bins

    pred = np.array([0.05, 0.15, 0.12, 0.95, 0.9, 0.55, 1.0])
    true = np.array([0.0, 1.0, 0.0, 1.0, 1.0, 0.5, 1.0])
    bins = reliability_bins(pred, true)
    # 0.05 -> bin 0; 0.15, 0.12 -> bin 1; 0.55 -> bin 5; 0.95, 0.9 and 1.0 (the closed upper
    # edge) -> bin 9.
    assert bins["count"] == [1, 2, 0, 0, 0, 1, 0, 0, 0, 3]
    assert bins["edges"] == pytest.approx([i / 10 for i in range(11)])
    for b, (p, t) in {0: (0.05, 0.0), 1: (0.135, 0.5), 5: (0.55, 0.5), 9: (0.95, 1.0)}.items():
        assert bins["mean_pred"][b] == pytest.approx(p) and bins["mean_true"][b] == pytest.approx(t)
    # ECE = (1 * 0.05 + 2 * 0.365 + 1 * 0.05 + 3 * 0.05) / 7 = 0.98 / 7 = 0.14.
    assert expected_calibration_error(pred, true) == pytest.approx(0.14)
    # MAE of the same cells: (0.05 + 0.85 + 0.12 + 0.05 + 0.1 + 0.05 + 0) / 7 = 1.22 / 7.
    assert np.abs(pred - true).mean() == pytest.approx(1.22 / 7)
    # Perfectly calibrated bins have ECE 0 even with errors inside a bin; 5 bins regroup.
    assert expected_calibration_error(np.array([0.3, 0.3]), np.array([0.0, 0.6])) == \
        pytest.approx(0.0)
    # 5 bins: {0.05, 0.15, 0.12} (mean 0.32 / 3 vs 1 / 3), {0.55} vs 0.5, {0.95, 0.9, 1.0}
    # vs 1: (3 * 0.68 / 3 + 0.05 + 3 * 0.05) / 7 = 0.88 / 7.
    assert expected_calibration_error(pred, true, bins=5) == pytest.approx(0.88 / 7)
    assert expected_calibration_error(np.full(4, 0.8), np.full(4, 0.5)) == pytest.approx(0.3)


def test_fea_t_mae_on_hand_made_rows():
    from grop_drake.learning.evaluate import _mae

    rows = [{"side": "south", "fea_t_pred": 0.5, "fea_t_labels": 0.25},
            {"side": "north", "fea_t_pred": 0.1, "fea_t_labels": 0.6, "fea_t_mc": 0.2},
            {"side": "south", "fea_t_pred": 0.9, "fea_t_labels": 0.9}]
    assert _mae(rows, "fea_t", "labels") == pytest.approx((0.25 + 0.5 + 0.0) / 3)
    assert _mae(rows, "fea_t", "labels", "south") == pytest.approx(0.125)
    assert _mae(rows, "fea_t", "labels", "north") == pytest.approx(0.5)
    assert _mae(rows, "fea_t", "mc") == pytest.approx(0.1)  # only the rows that have it
    assert np.isnan(_mae(rows, "fea_t", "mc", "south"))


# ---------------------------------------------------------------------------------- CLIs
def test_experiment_clis(dataset, tmp_path, capsys, quick_inference_benchmark):
    from experiments import bench_fcn, evaluate_fcn, train_fcn

    data, mc = dataset
    assert train_fcn.main(["--data", str(data), "--out", str(tmp_path / "run"), "--width", "4",
                           "--epochs", "1", "--num_threads", "1", "--quiet"]) == 0
    assert (tmp_path / "run" / "model.pt").is_file()
    assert evaluate_fcn.main(["--checkpoint", str(tmp_path / "run" / "model.pt"), "--data",
                              str(data), "--out", str(tmp_path / "ev"), "--num_examples", "1",
                              "--n_samples", "8", "--quiet"]) == 0
    assert "no --mc_data" in capsys.readouterr().out
    assert bench_fcn.main(["--models", "fcn_small", "--runs", "3", "--warmup", "1",
                           "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    # fcn_small at width 16 (batch norm, 3 + 2 CoordConv inputs), by hand: stem 5*16*9 + 32,
    # down1 16*32*9 + 64 + 32*32*9 + 64, down2 32*64*9 + 128 + 64*64*9 + 128, proj2
    # 64*32 + 32, fuse2 32*32*9 + 64, proj1 32*16 + 16, fuse1 16*16*9 + 32, head 16 + 1.
    assert result["models"]["fcn_small"]["params"] == 84497


def test_train_without_validation_split_and_sha_check(dataset, tmp_path):
    data, _ = dataset
    cfg = TrainConfig(epochs=1, patience=2, val_fraction=0.0, test_fraction=0.2, num_threads=1)
    result = train(read_shards(data), None, TINY, cfg, progress=False)
    assert result.split["val"] == [] and result.log["monitor"] == "train_loss"
    assert result.checkpoint is None and result.log["dataset"] is None
    copy = tmp_path / "copy"
    shutil.copytree(data, copy)
    a, b = load_dataset(copy).shard_paths[:2]
    b.write_bytes(a.read_bytes())  # a shard swapped in from elsewhere
    with pytest.raises(DatasetError, match="sha256 mismatch"):
        train(copy, None, TINY, cfg, progress=False)

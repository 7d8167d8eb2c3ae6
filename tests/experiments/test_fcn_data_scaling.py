"""The data-scaling study runs end to end on small synthetic datasets."""

import json

import pytest

from experiments import fcn_data_scaling
from grop_drake.learning.synthetic import SyntheticConfig, make_synthetic_dataset


@pytest.mark.slow
def test_scaling_study_trains_and_evaluates_each_training_set(tmp_path, monkeypatch):
    from grop_drake.learning import evaluate as module

    # The inference timing (2 x 120 forward passes per evaluation) is not what is tested.
    original = module.benchmark_inference
    monkeypatch.setattr(module, "benchmark_inference",
                        lambda *a, **k: original(*a, **{**k, "warmup": 2, "runs": 3}))
    small = make_synthetic_dataset(tmp_path / "small", SyntheticConfig(num_envs=3,
                                                                       tasks_per_env=2))
    large = make_synthetic_dataset(tmp_path / "large", SyntheticConfig(num_envs=6,
                                                                       tasks_per_env=2))
    held_out = make_synthetic_dataset(tmp_path / "eval", SyntheticConfig(
        num_envs=2, tasks_per_env=2, seed=99))
    mc = make_synthetic_dataset(tmp_path / "mc", SyntheticConfig(
        num_envs=2, tasks_per_env=2, seed=99, label_seed=7, trials=40))
    out = tmp_path / "study"
    rc = fcn_data_scaling.main(["--train", str(small), str(large), "--eval", str(held_out),
                                "--mc", str(mc), "--out", str(out), "--epochs", "1"])
    assert rc == 0
    results = json.loads((out / "results.json").read_text())
    assert [r["tasks"] for r in results["runs"]] == [6, 12]
    for r in results["runs"]:
        # Relations every correct triple satisfies (errors in [-1, 1]): MAE^2 <= Brier <=
        # MAE and ECE <= MAE (the triangle inequality inside each bin).
        mae, brier, ece = r["mae_mc"], r["brier_mc"], r["ece_mc"]
        assert 0 < mae < 1 and mae ** 2 <= brier + 1e-12 and brier <= mae + 1e-12
        assert ece <= mae + 1e-12
        assert r["fea_t_mae_mc"] is not None  # the Monte-Carlo tasks were matched
    assert "| small |" in (out / "results.md").read_text()

"""The data-scaling study runs end to end on small synthetic datasets."""

import json

from experiments import fcn_data_scaling
from grop_drake.learning.synthetic import SyntheticConfig, make_synthetic_dataset


def test_scaling_study_trains_and_evaluates_each_training_set(tmp_path):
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
        assert 0.0 <= r["mae_mc"] <= 1.0 and 0.0 <= r["ece_mc"] <= 1.0
        assert r["fea_t_mae_mc"] is not None
    assert "| small |" in (out / "results.md").read_text()

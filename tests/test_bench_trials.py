"""Smoke test of experiments.bench_trials on a tiny task set (no speed assertion)."""

import json

import pytest

from experiments import bench_trials


@pytest.mark.slow
def test_bench_json_keys_and_types(capsys):
    argv = ["--json", "--envs", "1", "--targets", "1", "--grid", "6x2", "--trials", "2",
            "--agreement_samples", "2",
            "--scenario_text", "{label_grid: {pitch_across: 0.5, pitch_along: 0.6}}"]
    assert bench_trials.main(argv) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1
    result = json.loads(out[0])
    assert set(result) == {"trials_per_s", "speedup", "agreement", "trials"}
    assert set(result["trials_per_s"]) == {"1", "2"}
    tps = result["trials_per_s"]
    # The speed-up is the ratio of the two throughputs (each rounded to 0.1 trial/s).
    assert result["speedup"] == pytest.approx(tps["2"] / tps["1"], rel=2e-3)
    # The agreement is a fraction of at most 2 sampled arm-stage trials (1.0 when none).
    assert result["agreement"] in (0.0, 0.5, 1.0)
    assert result["trials"] == 1 * 1 * 6 * 2 * 2

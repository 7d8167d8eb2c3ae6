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


@pytest.mark.slow
def test_bench_collision_json_and_identical_outcomes(capsys):
    from experiments import bench_collision

    argv = ["--json", "--envs", "1", "--targets", "1", "--trials", "1", "--repeats", "2",
            "--scenario_text", "{label_grid: {cols: 8, rows: 2}}"]
    assert bench_collision.main(argv) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(result) == {"fast_s", "reference_s", "speedup", "trials", "identical"}
    assert result["identical"] is True
    assert result["trials"] == 1 * 8 * 2 * 1 * 2
    assert result["fast_s"] > 0 and result["speedup"] == pytest.approx(
        result["reference_s"] / result["fast_s"], rel=0.02)

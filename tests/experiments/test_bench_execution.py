"""bench_execution: the kinematic trial model vs physics, and the fast mode vs the full one."""

import json

import pytest

from experiments import bench_execution


def test_bad_input_is_one_line_and_status_2(capsys):
    with pytest.raises(SystemExit) as e:
        bench_execution.main(["--envs", "0"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error: argument --envs" in err[0]


@pytest.mark.slow
def test_one_environment_three_ways(capsys, tmp_path):
    md = tmp_path / "check.md"
    assert bench_execution.main(["--envs", "1", "--trials_per_env", "2", "--seed", "777",
                                 "--json", "--markdown", str(md)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["trials"] == 2 and len(summary["rows"]) == 2 and summary["seed"] == 777
    for mode in ("full", "unload_only"):
        for key in ("cpu_s", "wall_s"):
            assert set(summary["modes"][mode][key]) >= {"median", "p95"}
    assert summary["realtime_factor"] > 0
    for row in summary["rows"]:
        assert row["agree"] == (row["kinematic_success"] == row["full_success"])
        assert row["fast_agrees"] == (row["fast_success"] == row["full_success"])
        assert row["full_sim_s"] > 0  # every trial simulated in full, failures included
        if not row["kinematic_success"]:
            assert row["fast_status"] == "skipped" and row["fast_sim_s"] == 0
    assert 0.0 <= summary["agreement_fast_full"] <= 1.0
    assert "--seed 777" in md.read_text()

"""bench_execution: the kinematic trial model vs the simulated station."""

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
def test_one_environment_both_ways(capsys):
    assert bench_execution.main(["--envs", "1", "--trials_per_env", "2", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["trials"] == 2 and len(summary["rows"]) == 2
    for row in summary["rows"]:
        assert row["agree"] == (row["kinematic_success"] == row["simulated_success"])
        if row["kinematic_success"]:
            # The trial model's unload was replayed: an object was released and judged.
            assert row["error"] is not None and row["simulated_release_time"] > 0
        else:
            assert not row["simulated_success"]
    assert 0.0 <= summary["agreement"] <= 1.0

"""The whole-table bench and the scale study end to end (tiny sizes)."""

import json

import pytest


@pytest.mark.slow
def test_bench_planning_num_objects_json(tiny_checkpoint, capsys):
    from experiments import bench_planning

    assert bench_planning.main(["--checkpoint", str(tiny_checkpoint), "--num_objects", "3",
                                "--capacity", "2", "--tasks", "1", "--plan_time_limit", "0.5",
                                "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["reference"] == "enumeration"
    for name, row in summary["methods"].items():
        assert set(row) >= {"median_s", "p95_s", "optimal", "gap", "proof_median_s"}, name
        assert row["optimal"] == 1.0 and row["gap"] == 0.0, (name, row)
    # Both searches side by side on the same tasks: the exact solver ran where it applies
    # (GROP's utility, no tie break), clingo everywhere in its own column.
    assert set(summary["solvers"]) == {"optimize", "clingo"}
    assert summary["solvers"]["optimize"] == summary["methods"]
    assert summary["solvers"]["optimize"]["grop"]["solver"] == "set_partition"
    assert {r["solver"] for r in summary["solvers"]["clingo"].values()} == {"clingo"}


@pytest.mark.slow
def test_scale_study_writes_results(tiny_checkpoint, tmp_path):
    from experiments import scale_study

    out = tmp_path / "scale"
    assert scale_study.main(["--out", str(out), "--checkpoint", str(tiny_checkpoint),
                             "--tasks", "1", "--sizes", "2,3", "--capacities", "inf,1",
                             "--plan_time_limit", "0.5", "--workers", "1"]) == 0
    data = json.loads((out / "results.json").read_text())
    rows = data["rows"]
    from experiments.report_studies import scale_section

    assert data["experiment"] == "scale_study"
    assert "| n | K | method |" in "\n".join(scale_section(data))
    opt = [r for r in rows if r["search"] == "optimize"]
    from experiments.bench_scale import SCALE_METHODS

    assert len(opt) == 2 * 2 * len(SCALE_METHODS)  # sizes x capacities x methods
    assert {"grop_irm", "petlon_standoff", "dvh"} <= {r["method"] for r in opt}
    assert {r["search"] for r in rows if r["method"] == "grop"} == {"optimize", "enumerate"}
    assert all(0.0 <= r["completion"] <= 1.0 and r["proved"] == 1.0 for r in opt)
    assert (out / "scale.png").stat().st_size > 0
    assert "| n | K |" in (out / "results.md").read_text()
    # Tasks are stored as they finish: a rerun resumes (here: one more task), keeping the
    # first task's records as they were; other settings are refused.
    first = json.loads((out / "records.json").read_text())
    argv = ["--out", str(out), "--checkpoint", str(tiny_checkpoint), "--sizes", "2,3",
            "--capacities", "inf,1", "--plan_time_limit", "0.5", "--workers", "1"]
    assert scale_study.main([*argv, "--tasks", "2", "--resume"]) == 0
    both = json.loads((out / "records.json").read_text())
    assert both[:len(first)] == first and {r["task"] for r in both} == {0, 1}
    assert scale_study.main([*argv, "--tasks", "2", "--resume", "--seed", "5"]) == 2


def test_scale_study_rejects_bad_sizes(capsys, tmp_path):
    from experiments import scale_study

    with pytest.raises(SystemExit) as exit_:
        scale_study.main(["--out", str(tmp_path / "s"), "--sizes", "0,3"])
    assert exit_.value.code == 2
    assert "--sizes: every size must be in 1..16" in capsys.readouterr().err

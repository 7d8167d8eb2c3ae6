"""Two goal-rivals runs paired goal by goal (grop_drake.studies.rival_pairs and its CLI)."""

import copy
import json

import numpy as np
import pytest
from scipy import stats

from experiments import goal_rivals_draws, goal_rivals_pair
from grop_drake.evaluation.store import ResultStore, StudyError, read_records
from grop_drake.studies.goal_rivals import evaluate_selectors
from grop_drake.studies.rival_pairs import RivalRunsError, compare_draws, pair_runs

PSI_OF = {"fcn_argmax": "fcn", "fcn_refined": "fcn", "irm_refined": "irm",
          "standoff": "uniform"}


def _run(fcn_wins: list[int], irm_wins: list[int]) -> list[dict]:
    """One (target, side) per task, 10 trials per goal."""
    return [{"env_index": t // 2, "task": t, "root_seed": 0, "trials": 10,
             "sides": [{"target": "t0", "side": "south", "class": "own_interior",
                        "selectors": {
                            "fcn_argmax": {"wins": f, "fea": 0.5, "goal": [t, 0, 0]},
                            "fcn_refined": {"wins": f, "fea": 0.5, "goal": [t, 1, 0]},
                            "irm_refined": {"wins": i, "fea": 0.5, "goal": [t, 2, 0]},
                            "standoff": {"wins": 5, "fea": 1.0, "goal": [t, 3, 0]}}}]}
            for t, (f, i) in enumerate(zip(fcn_wins, irm_wins, strict=True))]


def test_pairing_adds_the_other_checkpoints_selectors_and_pairs_them():
    base = _run([4, 6, 5, 7], [6, 6, 6, 6])
    other = _run([6, 8, 5, 9], [6, 6, 6, 6])
    merged = pair_runs(base, other, PSI_OF, "new_")
    names = set(merged[0]["sides"][0]["selectors"])
    assert names == set(PSI_OF) | {"new_fcn_argmax", "new_fcn_refined"}
    table = evaluate_selectors(merged, "fcn_refined")
    assert table["new_fcn_refined"]["all"]["minus_fcn_refined"]["mean"] == pytest.approx(0.15)
    vs_irm = evaluate_selectors(merged, "irm_refined")
    assert vs_irm["new_fcn_refined"]["all"]["minus_irm_refined"]["mean"] == pytest.approx(0.1)
    assert vs_irm["fcn_refined"]["all"]["minus_irm_refined"]["mean"] == pytest.approx(-0.05)
    assert base[0]["sides"][0]["selectors"].keys() == set(PSI_OF)  # inputs untouched


def test_pairing_refuses_runs_that_are_not_the_same_draws():
    base = _run([4, 6, 5, 7], [6, 6, 6, 6])
    moved = _run([4, 6, 5, 7], [6, 6, 7, 6])  # the IRM reads no FCN: it must agree
    with pytest.raises(RivalRunsError, match="irm_refined .* differs"):
        pair_runs(base, moved, PSI_OF, "new_")
    with pytest.raises(RivalRunsError, match="other tasks"):
        pair_runs(base, base[:3], PSI_OF, "new_")
    fewer = copy.deepcopy(base)
    fewer[1]["trials"] = 20
    with pytest.raises(RivalRunsError, match="trials"):
        pair_runs(base, fewer, PSI_OF, "new_")
    side = copy.deepcopy(base)
    side[2]["sides"][0]["side"] = "north"
    with pytest.raises(RivalRunsError, match="other run has"):
        pair_runs(base, side, PSI_OF, "new_")
    clash = copy.deepcopy(base)
    for r in clash:
        r["sides"][0]["selectors"]["new_fcn_argmax"] = {"wins": 1, "fea": 0.0, "goal": [0, 0, 0]}
    with pytest.raises(RivalRunsError, match="already a selector"):
        pair_runs(clash, clash, {**PSI_OF, "new_fcn_argmax": "uniform"}, "new_")
    with pytest.raises(RivalRunsError, match="no FCN"):
        pair_runs(base, base, {"irm_refined": "irm"}, "new_")


def _write_run(folder, records, psi_of=PSI_OF):
    identity = {"experiment": "goal_rivals", "mode": "evaluate", "checkpoint": str(folder)}
    with ResultStore(folder, identity) as store:
        for r in records:
            store.append(f"task_{r['task']:05d}", r)
    (folder / "results.json").write_text(json.dumps(
        {"mode": "evaluate", "world": "banquet", "trials": 10, "psi_of": psi_of}))


def test_read_records_verifies_and_changes_nothing(tmp_path):
    folder = tmp_path / "run"
    _write_run(folder, _run([4, 6], [6, 6]))
    path = folder / ResultStore.RECORDS
    path.write_bytes(path.read_bytes() + b'{"key": "torn')  # a killed run's last line
    before = path.read_bytes()
    assert sorted(read_records(folder)) == ["task_00000", "task_00001"]
    assert path.read_bytes() == before  # read only: the torn line stays for a resume
    lines = before.splitlines(keepends=True)
    path.write_bytes(lines[0].replace(b'"wins": 4', b'"wins": 9') + lines[1])
    with pytest.raises(StudyError, match="checksum"):
        read_records(folder)
    with pytest.raises(StudyError, match="no readable run"):
        read_records(tmp_path / "nothing")


def test_cli_pairs_two_runs_and_refuses_bad_input(tmp_path, capsys):
    _write_run(tmp_path / "a", _run([4, 6, 5, 7], [6, 6, 6, 6]))
    _write_run(tmp_path / "b", _run([6, 8, 5, 9], [6, 6, 6, 6]))
    out = tmp_path / "pair"
    argv = ["--base", str(tmp_path / "a"), "--other", str(tmp_path / "b"), "--prefix",
            "shift_", "--out", str(out)]
    assert goal_rivals_pair.main(argv) == 0
    result = json.loads((out / "results.json").read_text())
    assert result["vs_base"]["shift_fcn_refined"]["all"]["mean"] == pytest.approx(0.15)
    assert "shift_fcn_refined" in (out / "results.md").read_text()
    capsys.readouterr()
    _write_run(tmp_path / "c", _run([4, 6, 5, 7], [6, 6, 9, 6]))
    for bad, message in ((["--other", str(tmp_path / "c")], "differs between the runs"),
                         (["--other", str(tmp_path / "none")], "no goal_rivals result"),
                         (["--prefix", "a b"], "--prefix")):
        args = [*argv[:-2], "--out", str(tmp_path / "o2"), *bad]
        assert goal_rivals_pair.main(args) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: ") and message in err[0]
    assert not (tmp_path / "o2").exists()  # refused before anything was written


def _result(fcn_minus_irm: float, irm: float = 0.70, world: str = "banquet") -> dict:
    """A goal-rivals evaluate results.json, reduced to what compare_draws reads."""
    return {"mode": "evaluate", "world": world, "tasks": 30, "seed": 0, "trials": 30,
            "sides": 178, "psi_of": PSI_OF,
            "selectors": {"fcn_refined": {"all": {"truth": {"mean": irm + fcn_minus_irm}}},
                          "fcn_argmax": {"all": {"truth": {"mean": 0.6}}},
                          "irm_refined": {"all": {"truth": {"mean": irm}}},
                          "standoff": {"all": {"truth": {"mean": 0.63}}}},
            "vs_best_no_learning": {"reference": "irm_refined", "selectors": {
                "fcn_refined": {"all": {"mean": fcn_minus_irm}},
                "fcn_argmax": {"all": {"mean": 0.6 - irm}}}}}


def test_compare_draws_gives_each_groups_spread_and_a_welch_interval():
    a = [-0.007, -0.011, -0.010]
    b = [-0.002, -0.004, 0.000]
    groups, cmp = compare_draws({"1x": [(f"a{i}", _result(v)) for i, v in enumerate(a)],
                                 "3x": [(f"b{i}", _result(v)) for i, v in enumerate(b)]})
    assert [g.name for g in groups] == ["1x", "3x"]
    assert groups[0].values == tuple(a) and groups[1].runs == ("b0", "b1", "b2")
    assert groups[0].mean == pytest.approx(np.mean(a))
    assert groups[0].sd == pytest.approx(np.std(a, ddof=1))
    assert cmp["difference"] == pytest.approx(np.mean(b) - np.mean(a))
    expected = stats.ttest_ind(b, a, equal_var=False).confidence_interval(0.95)
    assert cmp["ci95"] == pytest.approx([expected.low, expected.high])
    assert cmp["ci95"][0] > 0  # these groups differ beyond their spread
    assert cmp["reference"] == "irm_refined"
    _, argmax = compare_draws({"1x": [("a", _result(-0.01))], "3x": [("b", _result(-0.02))]},
                              selector="fcn_argmax")
    assert argmax["difference"] == pytest.approx(0.0) and argmax["ci95"] is None  # one run each


def test_compare_draws_refuses_runs_that_are_not_the_same_draws():
    ok = [("a", _result(-0.01))]
    with pytest.raises(RivalRunsError, match="irm_refined .* differs"):
        compare_draws({"1x": ok, "3x": [("b", _result(-0.01, irm=0.71))]})
    with pytest.raises(RivalRunsError, match="world"):
        compare_draws({"1x": ok, "3x": [("b", _result(-0.01, world="banquet_guests"))]})
    with pytest.raises(RivalRunsError, match="two non-empty groups"):
        compare_draws({"1x": ok})
    with pytest.raises(RivalRunsError, match="named twice"):
        compare_draws({"1x": ok, "3x": ok})
    with pytest.raises(RivalRunsError, match="not one of its FCN selectors"):
        compare_draws({"1x": ok, "3x": [("b", _result(-0.01))]}, selector="standoff")
    calibrate = [("b", {**_result(-0.01), "mode": "calibrate"})]
    with pytest.raises(RivalRunsError, match="evaluate"):
        compare_draws({"1x": ok, "3x": calibrate})


def test_draws_cli_writes_the_comparison_and_refuses_bad_input(tmp_path, capsys):
    for name, v in (("a0", -0.007), ("a1", -0.011), ("b0", -0.002), ("b1", -0.004)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "results.json").write_text(json.dumps(_result(v)))
    out = tmp_path / "draws"
    run = [str(tmp_path / n) for n in ("a0", "a1", "b0", "b1")]
    argv = ["--group", "1x", *run[:2], "--group", "3x", *run[2:], "--out", str(out)]
    assert goal_rivals_draws.main(argv) == 0
    result = json.loads((out / "results.json").read_text())
    assert result["comparison"]["difference"] == pytest.approx(0.006)
    assert [g["sd"] for g in result["groups"]] == pytest.approx([0.002 * 2 ** 0.5,
                                                                  0.002 / 2 ** 0.5])
    assert "`3x` − `1x`: +0.0060" in (out / "results.md").read_text()
    capsys.readouterr()
    for bad, message in ((["--group", "1x", run[0], "--group", "3x"], "at least one run"),
                         (["--group", "1x", run[0], "--group", "1x", run[1]], "twice"),
                         (["--group", "1x", run[0], "--group", "3x", str(tmp_path / "no")],
                          "no goal_rivals result")):
        assert goal_rivals_draws.main([*bad, "--out", str(tmp_path / "o2")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: ") and message in err[0]
    assert not (tmp_path / "o2").exists()

"""The goal-rivals study (issue 20): classes, clustered intervals, the decision rule, the CLI's
refusals, and one tiny end-to-end run (slow)."""

import json
import math

import numpy as np
import pytest

from experiments import goal_rivals
from grop_drake.studies.goal_rivals import (
    REFINE_RADII,
    STANDOFF_CANDIDATES,
    clustered_mean,
    decide,
    evaluate_selectors,
    side_class,
    standoff_name,
)
from grop_drake.world.tables import TableGeometry

TABLE = TableGeometry((0.0, 0.0), (4.8, 0.9), 0.75)


def test_side_classes():
    assert side_class(TABLE, np.array([0.3, -0.2]), "south") == "own_interior"
    assert side_class(TABLE, np.array([0.3, -0.2]), "north") == "far_side"
    assert side_class(TABLE, np.array([0.3, 0.2]), "north") == "own_interior"
    for side in ("south", "north"):
        assert side_class(TABLE, np.array([-2.1, -0.2]), side) == "end_seat"
    assert side_class(TABLE, np.array([1.9, -0.2]), "south") == "own_interior"


def test_clustered_mean_by_hand():
    v = [1.0, 1.0, 0.0, 0.0]
    g = [0, 0, 1, 1]
    out = clustered_mean(v, g)
    m = 0.5
    sums = np.array([2.0 - 2 * m, 0.0 - 2 * m])
    se = math.sqrt(2 / 1 * np.sum(sums ** 2)) / 4
    assert out["mean"] == 0.5 and out["n"] == 4
    assert out["ci95"] == [round(m - 1.96 * se, 4), round(m + 1.96 * se, 4)]
    # Clustering matters: the same values in one cluster each give a narrower interval.
    assert clustered_mean(v, [0, 1, 2, 3])["ci95"] != out["ci95"]


def _record(task, wins: dict, fea: dict, cls="own_interior", trials=10):
    return {"task": task, "trials": trials,
            "sides": [{"class": cls, "selectors": {
                s: {"wins": w, "fea": fea.get(s, 1.0), "goal": [0, 0, 0]}
                for s, w in wins.items()}}]}


def test_evaluate_and_decide_on_records():
    names = [standoff_name(r) for r in STANDOFF_CANDIDATES]
    refine = [f"{p}_refine_{r:.4f}" for p in ("fcn", "irm") for r in REFINE_RADII]
    wins = {n: 5 for n in names + refine}
    wins[names[3]] = 9  # the best standoff candidate
    wins["fcn_refine_0.1250"] = 8
    wins["irm_refine_0.0000"] = 7
    records = [_record(0, wins, {"fcn_refine_0.1250": 0.6}),
               _record(1, {**wins, names[3]: 7}, {}, cls="end_seat")]
    table = evaluate_selectors(records, reference=names[0])
    assert table[names[3]]["all"]["truth"]["mean"] == pytest.approx(0.8)
    assert table[names[3]]["end_seat"]["truth"]["mean"] == pytest.approx(0.7)
    assert table[names[3]]["all"][f"minus_{names[0]}"]["mean"] == pytest.approx(0.3)
    # Fea^t - truth: 0.6 - 0.8 on task 0, 1.0 - 0.8 on task 1.
    assert table["fcn_refine_0.1250"]["all"]["fea_abs_err"] == pytest.approx(0.2)
    assert table["fcn_refine_0.1250"]["all"]["fea_bias"] == pytest.approx(0.0)
    decision, means = decide(records)
    assert decision.standoff == STANDOFF_CANDIDATES[3]
    assert decision.fcn_refine == 0.125 and decision.irm_refine == 0.0
    assert means[names[3]] == pytest.approx(0.8)
    # Ties go to the first candidate.
    flat = {n: 5 for n in names + refine}
    assert decide([_record(0, flat, {})])[0].standoff == STANDOFF_CANDIDATES[0]


@pytest.mark.parametrize("argv, message", [
    (["--mode", "calibrate", "--seed", "3"], "calibration uses root seeds"),
    (["--mode", "evaluate", "--seed", "7001"], "evaluation seeds are"),
    (["--mode", "evaluate"], "needs --decision"),
])
def test_cli_refusals(tmp_path, capsys, argv, message):
    rc = goal_rivals.main(["--out", str(tmp_path / "o"), *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("error: ") and message in err[0]


def test_cli_refuses_a_bad_decision(tmp_path, capsys):
    bad = tmp_path / "r.json"
    bad.write_text(json.dumps({"decision": {"standoff": -1}}))
    rc = goal_rivals.main(["--out", str(tmp_path / "o"), "--mode", "evaluate", "--decision",
                           str(bad)])
    assert rc == 2 and "not a calibration result" in capsys.readouterr().err


@pytest.mark.slow
def test_tiny_evaluation_end_to_end(tmp_path):
    decision = tmp_path / "calib.json"
    decision.write_text(json.dumps({"decision": {"standoff": 0.4, "nudge_step": 0.05,
                                                 "max_nudge": 0.6, "fcn_refine": 0.125,
                                                 "irm_refine": 0.0}}))
    out = tmp_path / "eval"
    rc = goal_rivals.main(["--out", str(out), "--mode", "evaluate", "--decision",
                           str(decision), "--num_tasks", "1", "--num_envs", "1", "--trials",
                           "2", "--executor", "serial", "--quiet"])
    assert rc == 0
    result = json.loads((out / "results.json").read_text())
    assert set(result["selectors"]) >= {"standoff", "irm_argmax", "fcn_refined", "mc1_argmax"}
    # The report and the frontier's title name the world they scored.
    assert result["world"] == "banquet"
    assert (out / "results.md").read_text().startswith("# Goal rivals (evaluate, world banquet)")
    # The shipped checkpoint has a calibration for this world: the FCN rules are planned again
    # with calibrated Fea^t, the same goals, and Fea^t = g(raw Fea^t).
    from grop_drake.learning.checkpoint import CheckpointRef
    from grop_drake.learning.fea_calibration import CheckpointCalibrations
    from grop_drake.planning.config import goal_rule_key
    from grop_drake.studies.goal_rivals import FEA_SELECTORS
    from grop_drake.world.scenario_io import LoadScenario

    assert {"fcn_smp_cal", "fcn_argmax_cal"} <= set(result["selectors"])
    g = CheckpointCalibrations(CheckpointRef.shipped(), LoadScenario()).get(
        goal_rule_key(FEA_SELECTORS["fcn_argmax"]))
    record = json.loads((out / "records.jsonl").read_text().splitlines()[0])["data"]
    for side in record["sides"]:
        raw, cal = side["selectors"]["fcn_argmax"], side["selectors"]["fcn_argmax_cal"]
        assert raw["goal"] == cal["goal"] and raw["wins"] == cal["wins"]
        assert cal["fea"] == pytest.approx(g(raw["fea"]), abs=2e-6)
    assert (out / "frontier.png").stat().st_size > 0
    # More planning-time trials cost more.
    s = result["seconds"]
    assert s["mc10_argmax"]["psi_s"] > s["mc1_argmax"]["psi_s"]


def test_selector_probe_scores_the_irm_with_its_own_expectation():
    from grop_drake.studies.selector_probe import evaluate_selectors as probe
    from grop_drake.studies.selector_probe import irm_selectors

    side = {"h": [0.9, 0.1, 0.0], "h_irm": [0.0, 0.5, 0.3], "d": [0.5, 0.6, 0.7],
            "truth": [0.2, 0.7, 0.4], "truth_a": [0.2, 0.7, 0.4], "truth_b": [0.2, 0.7, 0.4],
            "h_blur0.05": [0.9, 0.1, 0.0], "h_blur0.10": [0.9, 0.1, 0.0]}
    sel = irm_selectors(side)
    assert sel["irm_argmax_h"][0].tolist() == [0.0, 1.0, 0.0]
    assert sel["irm_smp_h"][0] == pytest.approx([0.0, 0.5 / 0.8, 0.3 / 0.8])
    s = probe([{"sides": [side]}], 0.95)["selectors"]
    assert s["irm_argmax_h"]["truth_all"] == pytest.approx(0.7)
    assert s["irm_argmax_h"]["abs_err_all"] == pytest.approx(0.2)  # |0.5 - 0.7|, not the FCN's
    assert s["argmax_h"]["truth_all"] == pytest.approx(0.2)
    # Records from before the IRM: no IRM selectors, nothing else changes.
    old = {k: v for k, v in side.items() if k != "h_irm"}
    assert irm_selectors(old) == {} and "irm_argmax_h" not in probe([{"sides": [old]}],
                                                                      0.95)["selectors"]


def _calibration_record(task, fea, wins, mode="calibrate_fea", seed=7000, trials=10):
    return {**_record(task, {"fcn_argmax": wins}, {"fcn_argmax": fea}, trials=trials),
            "mode": mode, "root_seed": seed}


def test_the_fea_calibration_is_fitted_on_calibration_records_only():
    from grop_drake.feasibility.calibration import FeaCalibrationError, fit_fea_calibration
    from grop_drake.planning.config import goal_rule_key
    from grop_drake.studies.goal_rivals import (
        FEA_SELECTORS,
        calibrated_fea_errors,
        fit_calibrations,
        fit_from_records,
    )

    # The FCN's argmax is over-confident: Fea^t 0.9 succeeds 5/10, 0.5 succeeds 2/10, ...
    rng = np.random.default_rng(0)
    fea = rng.uniform(0.3, 1.0, 40)
    calib = [_calibration_record(k, float(f), int(round(10 * f ** 3))) for k, f in
             enumerate(fea)]
    g = fit_from_records(calib, "fcn_argmax", FEA_SELECTORS["fcn_argmax"], "w" * 64)
    # The one procedure, on exactly the records' pairs, for the rule's key.
    truth = [r["sides"][0]["selectors"]["fcn_argmax"]["wins"] / 10 for r in calib]
    same = fit_fea_calibration(fea, truth, np.arange(40), goal_rule=g.goal_rule,
                               world_sha256="w" * 64, trials=10, root_seed=7000, source="x")
    assert (g.x, g.y, g.fit.method) == (same.x, same.y, same.fit.method)
    assert g.goal_rule == goal_rule_key(FEA_SELECTORS["fcn_argmax"])
    assert g.fit.method != "identity" and g.fit.root_seed == 7000 and g.fit.pairs == 40
    assert all(np.diff(g.y) >= 0)
    # An evaluation record among them -- by its mode or by its seed -- is refused.
    for bad in (_calibration_record(99, 0.9, 5, mode="evaluate", seed=0),
                _calibration_record(99, 0.9, 5, mode="calibrate_fea", seed=3)):
        with pytest.raises(FeaCalibrationError, match="calibration records only"):
            fit_from_records([*calib, bad], "fcn_argmax", FEA_SELECTORS["fcn_argmax"], "w")
    with pytest.raises(FeaCalibrationError, match="calibration records"):
        fit_calibrations(calib, "evaluate", None, "w")
    # Applied to evaluation records exactly as the planner applies it: g(raw Fea^t).
    evaluation = [_record(5, {"fcn_argmax": 5}, {"fcn_argmax": 0.9})]
    err = calibrated_fea_errors(evaluation, {"fcn_argmax": g})
    assert err["fcn_argmax"]["fea_abs_err"] == pytest.approx(abs(g(0.9) - 0.5), abs=1e-4)
    raw = evaluate_selectors(evaluation)["fcn_argmax"]["all"]
    assert raw["fea_abs_err"] == pytest.approx(0.4)


def test_fea_diagnostics_by_hand():
    from grop_drake.studies.goal_rivals import fea_diagnostics

    # Fea^t 0 and 1 with matching truths: a perfect F has no noise to show, and the
    # in-sample isotonic fit is exact.
    records = [_record(0, {"s": 0}, {"s": 0.0}), _record(1, {"s": 10}, {"s": 1.0})]
    d = fea_diagnostics(records, ["s"])["s"]
    assert d == {"noise_floor": 0.0, "isotonic_in_sample": 0.0, "n": 2}
    # At p = 0.5 with 10 trials: E|Bin(10, .5)/10 - .5| = 0.123046875.
    d = fea_diagnostics([_record(0, {"s": 5}, {"s": 0.5})], ["s"])["s"]
    assert d["noise_floor"] == pytest.approx(0.123, abs=1e-3)


def test_the_world_label_marks_a_changed_scenario():
    from grop_drake.cli import scenario_from_args

    parser = goal_rivals.build_parser()

    def label(*extra):
        args = parser.parse_args(["--out", "x", "--mode", "evaluate", *extra])
        return goal_rivals.world_label(args, scenario_from_args(args))

    assert label() == "banquet"
    assert label("--scenario_name", "banquet_guests") == "banquet_guests"
    assert label("--scenario_name", "banquet_guests", "--scenario_text",
                 "{noise: {sigma_xy: 0.07}}") == "banquet_guests, modified"

"""The task-level Fea^t calibration (issue 20 item 4): monotone, fitted by one procedure,
round-trips through its file."""

import json

import numpy as np
import pytest

from grop_drake.feasibility.calibration import (
    FIT_METHODS,
    FeaCalibration,
    FeaCalibrationError,
    FeaCalibrationFile,
    cross_validated_mae,
    fit_fea_calibration,
    fit_knots,
)

WORLD = "w" * 64


def _overconfident(n=300, seed=0):
    """Pairs where the truth is Fea^t squared plus noise (Fea^t overestimates), 5 per task."""
    rng = np.random.default_rng(seed)
    fea = rng.uniform(0, 1, n)
    truth = np.clip(fea ** 2 + rng.normal(0, 0.05, n), 0, 1)
    return fea, truth, np.arange(n) // 5


@pytest.mark.parametrize("method", FIT_METHODS)
def test_every_candidate_is_monotone_and_in_the_unit_interval(method):
    for seed in range(5):
        fea, truth, _ = _overconfident(120, seed)
        x, y = fit_knots(fea, truth, method)
        assert np.all(np.diff(x) > 0) and np.all(np.diff(y) >= 0)
        assert x.min() >= 0 and x.max() <= 1 and y.min() >= 0 and y.max() <= 1
        g = FeaCalibration("rule", WORLD, tuple(x), tuple(y))  # the constructor accepts it
        grid = np.linspace(-0.5, 1.5, 201)
        assert np.all(np.diff(g.apply(grid)) >= 0)


def test_the_isotonic_fits_by_hand():
    fea = [0.4, 0.5, 0.9]
    truth = [0.3, 0.2, 0.5]  # 0.3 > 0.2 violates monotonicity: pooled to 0.25
    x, y = fit_knots(fea, truth, "isotonic_step")
    assert x.tolist() == [0.4, 0.5, 0.9] and y == pytest.approx([0.25, 0.25, 0.5])
    x, y = fit_knots(fea, truth, "isotonic_centred")
    assert x == pytest.approx([0.45, 0.9]) and y == pytest.approx([0.25, 0.5])
    g = FeaCalibration("rule", WORLD, tuple(x), tuple(y))
    assert g(0.675) == pytest.approx(0.375) and g(0.0) == 0.25 and g(1.0) == 0.5
    assert fit_knots(fea, truth, "identity")[1].tolist() == [0.0, 1.0]


def test_a_decreasing_map_is_refused():
    with pytest.raises(FeaCalibrationError, match="monotone"):
        FeaCalibration("rule", WORLD, (0.2, 0.8), (0.6, 0.4))
    with pytest.raises(FeaCalibrationError, match="increasing"):
        FeaCalibration("rule", WORLD, (0.8, 0.2), (0.4, 0.6))
    with pytest.raises(FeaCalibrationError, match=r"\[0, 1\]"):
        FeaCalibration("rule", WORLD, (0.2, 0.8), (0.4, 1.6))


def test_the_procedure_chooses_by_held_out_error_and_refits_on_everything():
    fea, truth, task = _overconfident()
    g = fit_fea_calibration(fea, truth, task, goal_rule="rule", world_sha256=WORLD, trials=20,
                            root_seed=7000, source="test")
    cv = dict(g.fit.cv_mae)
    assert set(cv) == set(FIT_METHODS) and g.fit.method == min(cv, key=cv.get)
    assert g.fit.method != "identity" and cv["identity"] > 0.1  # Fea^t^2 vs Fea^t: off
    assert cv[g.fit.method] == pytest.approx(cross_validated_mae(fea, truth, task,
                                                                 g.fit.method), abs=1e-6)
    # Refitted on all pairs: the knots are those of the chosen candidate on everything.
    x, y = fit_knots(fea, truth, g.fit.method)
    assert g.x == tuple(x) and g.y == tuple(y)
    assert (g.fit.pairs, g.fit.tasks) == (300, 60)
    # It corrects the over-confidence on fresh pairs.
    f2, t2, _ = _overconfident(seed=9)
    assert np.abs(g.apply(f2) - t2).mean() < 0.5 * np.abs(f2 - t2).mean()


def test_a_calibrated_psi_keeps_the_identity():
    """Truth equal to Fea^t: no candidate beats the identity, and ties go to the simpler."""
    fea = np.linspace(0.05, 0.95, 50)
    g = fit_fea_calibration(fea, fea, np.arange(50) // 5, goal_rule="rule",
                            world_sha256=WORLD, trials=20, root_seed=7000, source="test")
    assert g.fit.method == "identity" and g(0.37) == 0.37


def test_cross_validation_never_splits_a_task():
    """All pairs of one task are held out together: with one task per fold value, the
    held-out fit sees none of the task's pairs (a task of outliers is not fitted away)."""
    fea = np.array([0.2, 0.2, 0.8, 0.8] * 5)
    truth = np.array([0.0, 0.0, 1.0, 1.0] * 4 + [1.0, 1.0, 0.0, 0.0])
    task = np.repeat(np.arange(5), 4)
    # Task 4 is reversed; its pairs are scored by a fit on tasks 0-3 (step 0 -> 1): all off.
    assert cross_validated_mae(fea, truth, task, "isotonic_step") == pytest.approx(
        (16 * 0.25 + 4 * 1.0) / 20, abs=0.02)


def test_the_file_round_trips_exactly(tmp_path):
    fea, truth, task = _overconfident()
    entries = tuple(fit_fea_calibration(fea, truth, task, goal_rule=rule, world_sha256=WORLD,
                                        trials=20, root_seed=7000, source="test")
                    for rule in ("argmax", "smp"))
    data = FeaCalibrationFile("c" * 64, entries)
    path = data.save(tmp_path / "x.fea_calibration.json")
    back = FeaCalibrationFile.load(path)
    assert back == data  # knots are floats written by repr: exact
    assert back.find(WORLD, "argmax") == entries[0] and back.find(WORLD, "other") is None
    assert back.find("v" * 64, "argmax") is None
    for f in np.linspace(0, 1, 11):
        assert back.find(WORLD, "smp")(f) == entries[1](f)
    # One entry per (world, rule): a refit replaces its entry.
    refit = FeaCalibration("argmax", WORLD, (0.0, 1.0), (0.1, 0.9))
    assert data.with_entries([refit]).find(WORLD, "argmax") == refit
    with pytest.raises(FeaCalibrationError, match="one entry"):
        FeaCalibrationFile("c" * 64, (refit, refit))


@pytest.mark.parametrize("text, message", [
    ("not json", "cannot read"),
    (json.dumps({"format": "other"}), "not a grop_drake.fea_calibration/1"),
    (json.dumps({"format": "grop_drake.fea_calibration/1", "checkpoint_sha256": "c",
                 "entries": [{"goal_rule": "r", "world_sha256": "w", "x": [0.2, 0.8],
                              "y": [0.9, 0.1]}]}), "monotone"),
    (json.dumps({"format": "grop_drake.fea_calibration/1", "entries": []}), "malformed"),
])
def test_a_damaged_file_is_one_clear_error(tmp_path, text, message):
    path = tmp_path / "bad.fea_calibration.json"
    path.write_text(text)
    with pytest.raises(FeaCalibrationError, match=message):
        FeaCalibrationFile.load(path)

"""The rival fitted on training labels: every candidate scored, the lowest Brier chosen."""

import numpy as np
import pytest

from grop_drake.dataset.collect import CollectParams, collect_dataset
from grop_drake.dataset.store import load_dataset
from grop_drake.studies.rival_fit import CLEARANCES, NOISE_SCALES, fit_irm
from grop_drake.world.scenario_io import LoadScenario, with_overrides

SCENARIO_TEXT = "{label_grid: {pitch_across: 0.25, pitch_along: 0.3}}"


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    scenario = LoadScenario(scenario_text=SCENARIO_TEXT)
    out = tmp_path_factory.mktemp("fit") / "ds"
    collect_dataset(out, scenario, CollectParams(num_envs=1, tasks_per_env=1, grid=(8, 4),
                                                 trials=3, seed=5))
    return scenario, fit_irm(load_dataset(out), scenario)


def test_every_candidate_is_scored_and_the_lowest_wins(fitted):
    scenario, r = fitted
    brier = np.asarray(r["brier"])
    assert brier.shape == (len(CLEARANCES), len(NOISE_SCALES)) and r["cells"] == 32
    i, j = np.unravel_index(np.argmin(brier), brier.shape)
    assert r["chosen"] == {"irm_clearance": CLEARANCES[i], "irm_noise_scale": NOISE_SCALES[j],
                           "brier": brier[i, j]}
    assert r["default_brier"] == brier[0, 0]  # (0, 1): the unfitted model
    # The parameters change the scores (a wiring that ignored them would give equal rows).
    assert len({round(v, 9) for v in brier.ravel()}) > 1
    # The override it names is a valid scenario with the chosen values.
    chosen = with_overrides(scenario, r["scenario_text"])
    assert chosen.baselines.irm_clearance == r["chosen"]["irm_clearance"]
    assert chosen.baselines.irm_noise_scale == r["chosen"]["irm_noise_scale"]
    assert r["judge"] == "kinematic" and r["uniform_brier"] > 0

"""Tests of the one checkpoint rule: ``CheckpointRef.resolve`` and ``CheckpointRef.load_for``."""

from pathlib import Path

import pytest

from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.learning.checkpoint import FAMILY_CHECKPOINTS, CheckpointError, CheckpointRef
from grop_drake.planning.evaluators import FcnEvaluator
from grop_drake.resources import shipped_checkpoint
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import make_environment
from tests.test_cli_faults import one_line_error

# A camera with another pixel size than the shipped one (the checkpoints are trained on 0.025).
_COARSE_CAMERA = "{camera: {meters_per_pixel: 0.05}}"


def test_resolve_each_input_kind(tiny_checkpoint, tmp_path):
    shipped = CheckpointRef.resolve(None)
    assert shipped == CheckpointRef.shipped()
    assert shipped.path == shipped_checkpoint().resolve()
    ref = CheckpointRef.from_path(tiny_checkpoint)
    assert CheckpointRef.resolve(ref) is ref
    assert CheckpointRef.resolve(str(tiny_checkpoint)) == ref
    assert CheckpointRef.resolve(Path(tiny_checkpoint)) == ref
    assert ref != shipped  # the path is honoured, not replaced by the shipped file
    with pytest.raises(CheckpointError, match="checkpoint not found"):
        CheckpointRef.resolve(tmp_path / "missing.pt")
    with pytest.raises(TypeError, match="got int"):
        CheckpointRef.resolve(3)


def test_load_for_checks_the_scenario_image_geometry(tiny_checkpoint):
    ref = CheckpointRef.resolve(tiny_checkpoint)
    scenario = LoadScenario()
    model, meta = ref.load_for(scenario)
    assert meta["image_geometry"] == geometry_from_scenario(scenario)[0]
    assert model.config.input_width == geometry_from_scenario(scenario)[0].width
    coarse = LoadScenario(scenario_text=_COARSE_CAMERA)
    with pytest.raises(CheckpointError, match="trained on images") as e:
        ref.load_for(coarse)
    assert "\n" not in str(e.value)


def test_a_checkpoint_of_another_geometry_is_one_cli_line(capsys, tmp_path, tiny_checkpoint):
    from experiments import fig3_methods

    out = tmp_path / "run"
    rc = fig3_methods.main(["--out", str(out), "--num_tasks", "1", "--num_envs", "1",
                            "--trials", "1", "--methods", "grop", "--executor", "serial",
                            "--quiet", "--checkpoint", str(tiny_checkpoint),
                            "--scenario_text", _COARSE_CAMERA])
    one_line_error(capsys, rc, "trained on images")
    assert not out.exists()


def test_each_family_gets_its_own_shipped_checkpoint():
    default = CheckpointRef.shipped()
    assert CheckpointRef.shipped(LoadScenario()) == default
    assert CheckpointRef.shipped(LoadScenario(scenario_name="banquet_people")) == default
    for name, file in FAMILY_CHECKPOINTS.items():
        scenario = LoadScenario(scenario_name=name)
        ref = CheckpointRef.resolve(None, scenario)
        assert ref == CheckpointRef.shipped(scenario) != default
        assert ref.path == shipped_checkpoint(file).resolve()
        ref.load_for(scenario)  # trained on the family's image geometry
        # A variant of the family is another world: no shipped network was trained for it.
        variant = LoadScenario(scenario_name=name, scenario_text="{noise: {sigma_xy: 0.07}}")
        assert CheckpointRef.shipped(variant) == default
        # The evaluators resolve the same way (None: the scenario's shipped checkpoint).
        evaluator = FcnEvaluator.from_checkpoint(None, scenario, make_environment(scenario, 0))
        expected, _ = ref.load_for(scenario)
        assert all((a == b).all() for a, b in zip(evaluator.model.state_dict().values(),
                                                  expected.state_dict().values(), strict=True))
    assert len(set(FAMILY_CHECKPOINTS.values())) == len(FAMILY_CHECKPOINTS)


def test_a_run_warns_only_where_the_images_or_labels_differ(tiny_checkpoint, tmp_path):
    """The training world is recorded; a run that differs only in a rival's parameters, a
    velocity or the station's settings is that world (the physics stages' fitted IRM warned
    before), one with other chairs is not."""
    import dataclasses

    from grop_drake.learning.checkpoint import load_checkpoint, save_checkpoint
    from grop_drake.world.scenario_io import scenario_fingerprint, with_overrides

    scenario = LoadScenario()
    model, meta = load_checkpoint(tiny_checkpoint)
    path = save_checkpoint(tmp_path / "m.pt", model, model.config, None, None, {},
                           image_geometry=meta["image_geometry"],
                           scenario_sha256=scenario_fingerprint(scenario))
    ref = CheckpointRef.from_path(path)
    assert ref.scenario_mismatch(scenario) is None
    assert ref.scenario_mismatch(with_overrides(
        scenario, {"baselines": {"irm_clearance": 0.06}, "navigation": {"velocity": 0.2},
                   "simulation": {"settle_time": 0.4}})) is None
    other = with_overrides(scenario, {"environment": {"max_chairs": 5}})
    assert "trained in another scenario" in ref.scenario_mismatch(other)
    assert "trained in another scenario" in ref.scenario_mismatch(
        dataclasses.replace(scenario, robot_start=[-1.2, -2.3, -1.5]))
    assert ref.scenario_mismatch(scenario_fingerprint(scenario)) is None


def test_the_shipped_checkpoints_warn_outside_their_shipped_world():
    """A variant of the default world planned with the shipped network says so (before: it
    silently used fcn_small); each family's own checkpoint in its own world does not."""
    from grop_drake.world.scenario_io import with_overrides

    for name in ("banquet", *FAMILY_CHECKPOINTS):
        scenario = LoadScenario(scenario_name=name)
        assert CheckpointRef.shipped(scenario).scenario_mismatch(scenario) is None, name
    default = LoadScenario()
    noisier = with_overrides(default, {"noise": {"sigma_xy": 0.1}})
    warning = CheckpointRef.shipped(noisier).scenario_mismatch(noisier)
    assert "fcn_small.pt was trained in the shipped world 'banquet'" in warning
    fitted = with_overrides(default, {"baselines": {"irm_clearance": 0.06}})
    assert CheckpointRef.shipped(fitted).scenario_mismatch(fitted) is None

"""Test-session settings shared by every test module.

Drake's pip wheel registers ``drake_models`` as a network-only remote package in every
PackageMap, and ``DRAKE_ALLOW_NETWORK=meshcat`` alone makes constructing any Parser throw.
We therefore allow Meshcat plus lazy package fetching, and prove that nothing is fetched
(tests/test_offline.py: an empty XDG_CACHE_HOME stays empty; no file names drake_models).
"""

import os

os.environ["DRAKE_ALLOW_NETWORK"] = "meshcat:package_map"

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def make_tiny_checkpoint():
    """Factory: ``make(folder, dataset_sha256=None) -> path`` of a real (tiny, 1-epoch) FCN
    trained on the synthetic dataset (no mocked network anywhere)."""

    def make(folder, dataset_sha256=None):
        from grop_drake.image_geometry import LabelGrid, TopDownImageGeometry
        from grop_drake.learning.checkpoint import save_checkpoint
        from grop_drake.learning.config import ModelConfig, TrainConfig
        from grop_drake.learning.synthetic import SyntheticConfig, make_synthetic_dataset
        from grop_drake.learning.train import train

        data = make_synthetic_dataset(folder / "data",
                                      SyntheticConfig(num_envs=3, tasks_per_env=2))
        run = train(data, None, ModelConfig(width=4), TrainConfig(epochs=1, batch_size=4),
                    progress=False)
        return save_checkpoint(folder / "fcn.pt", run.model, run.model_config, None,
                               dataset_sha256, {}, image_geometry=TopDownImageGeometry(),
                               label_grid=LabelGrid())

    return make


@pytest.fixture(scope="session")
def tiny_checkpoint(tmp_path_factory, make_tiny_checkpoint):
    """One tiny real checkpoint shared by the planning tests."""
    return make_tiny_checkpoint(tmp_path_factory.mktemp("fcn"))

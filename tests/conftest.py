"""Test-session settings shared by every test module.

Drake's pip wheel registers ``drake_models`` as a network-only remote package in every
PackageMap, and ``DRAKE_ALLOW_NETWORK=meshcat`` alone makes constructing any Parser throw.
We therefore allow Meshcat plus lazy package fetching, and prove that nothing is fetched
(tests/test_offline.py: an empty XDG_CACHE_HOME stays empty; no file names drake_models).

The tiny studies (Fig. 3, Table I, the R sweep) run once per session here, with the command
lines of :mod:`tests.helpers`; tests/experiments/test_golden.py pins their numbers,
tests/experiments/test_studies.py
checks their files and the report built from them.
"""

import os

os.environ["DRAKE_ALLOW_NETWORK"] = "meshcat:package_map"

import pytest  # noqa: E402

from tests import helpers  # noqa: E402


@pytest.fixture(scope="session")
def make_tiny_checkpoint():
    """Factory: ``make(folder, dataset_sha256=None) -> path`` of a real (tiny, 1-epoch) FCN
    trained on the synthetic dataset (no mocked network anywhere)."""
    return helpers.make_tiny_checkpoint


@pytest.fixture(scope="session")
def tiny_checkpoint(tmp_path_factory, make_tiny_checkpoint):
    """One tiny real checkpoint shared by the planning tests."""
    return make_tiny_checkpoint(tmp_path_factory.mktemp("fcn"))


@pytest.fixture(scope="session")
def closed_form_checkpoint(tmp_path_factory):
    """The golden studies' checkpoint: a network known in closed form (the same heatmaps on
    every CPU; :func:`tests.helpers.make_closed_form_checkpoint`)."""
    return helpers.make_closed_form_checkpoint(tmp_path_factory.mktemp("closed_form"))


def _tiny_study(name, tmp_path_factory, checkpoint):
    from tools.golden import run_study

    out = tmp_path_factory.mktemp(name) / "run"
    return out, run_study(name, out, checkpoint)


@pytest.fixture(scope="session")
def fig3_run(closed_form_checkpoint, tmp_path_factory):
    """``(out, argv)`` of the tiny Fig. 3 study (3 tasks, 1 trial per cell, serial)."""
    return _tiny_study("fig3", tmp_path_factory, closed_form_checkpoint)


@pytest.fixture(scope="session")
def table1_run(closed_form_checkpoint, tmp_path_factory):
    """``(out, argv)`` of the tiny Table I study (2 tasks, three velocities)."""
    return _tiny_study("table1", tmp_path_factory, closed_form_checkpoint)


@pytest.fixture(scope="session")
def tradeoff_run(closed_form_checkpoint, tmp_path_factory):
    """``(out, argv)`` of the tiny R sweep (2 tasks, R in {10, 80})."""
    return _tiny_study("tradeoff", tmp_path_factory, closed_form_checkpoint)

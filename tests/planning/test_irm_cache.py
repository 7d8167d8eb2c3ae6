"""The IRM map's key (a whitelist of what a noise-free trial on the empty table reads) and its
optional on-disk node cache (read back without a trial, in another process too; corrupt or
foreign files are not used)."""

import dataclasses
import shutil
import subprocess
import sys
import textwrap
from dataclasses import dataclass

import numpy as np
import pytest

from grop_drake.planning import reachability
from grop_drake.planning.reachability import (
    MAP_FIELDS,
    NODE_FOLDER,
    IrmEvaluator,
    IrmLattice,
    irm_node,
    map_key,
    node_cache_key,
    node_cache_path,
)
from grop_drake.trials.trial import TrialWorld
from grop_drake.world.scenario import Scenario
from grop_drake.world.scenario_io import LoadScenario, scenario_from_yaml
from grop_drake.world.scene import Environment
from grop_drake.world.tables import table_geometry

#: test_reachability's coarse lattice; node (2, 1) is 0.30 m from the south edge, far from
#: the ends (its own target is SOUTH's; SOUTH's reach map also reads node (2, 0), with
#: weight 0).
LATTICE = IrmLattice(edge_step=0.15, end_step=1.5, end_cap=1.5)
NODE = (2, 1)
END_NODE = (2, 0)
SOUTH = np.array([0.0, -0.15, 0.75])


@pytest.fixture(scope="module")
def scenario():
    return LoadScenario()


# ------------------------------------------------------------------------------ map_key
def test_the_default_world_and_its_cluttered_family_share_one_map(scenario):
    key = map_key(scenario)
    assert map_key(LoadScenario(scenario_name="banquet_tabletop")) == key
    assert map_key(LoadScenario(scenario_name="banquet_people")) == key
    assert map_key(LoadScenario(scenario_text="{noise: {sigma_xy: 0.15}, label_grid: "
                                              "{rows: 4}, simulation: {settle_time: 1.0}}")) == key


@pytest.mark.parametrize("override", [
    "{manipulation: {unload_tolerance: 0.05}}",
    "{navigation: {inflation_radius: 0.3}}",
    "{camera: {width: 48}}",
    "{robot_start: [-1.0, -2.4, -1.5707963]}",
])
def test_what_the_trial_reads_changes_the_key(scenario, override):
    assert map_key(LoadScenario(scenario_text=override)) != map_key(scenario)


def test_the_directives_change_the_key(scenario):
    assert map_key(LoadScenario(scenario_name="banquet_shifted")) != map_key(scenario)


def test_the_key_is_the_whitelist_and_defaults(scenario):
    tabletop = LoadScenario(scenario_name="banquet_tabletop")
    parsed = scenario_from_yaml(map_key(tabletop))
    default = Scenario()
    for f in dataclasses.fields(Scenario):
        want = getattr(tabletop if f.name in MAP_FIELDS else default, f.name)
        assert repr(getattr(parsed, f.name)) == repr(want), f.name  # Drake's types: no ==
    assert tabletop.tabletop != default.tabletop  # so the test above sees a reset


def test_a_new_scenario_section_needs_no_listing(scenario):
    """A field added to Scenario later (another world family's section) is at its default in
    the key without anyone listing it: the key is built from :data:`MAP_FIELDS` only."""

    @dataclass
    class WithGuests(Scenario):
        guests: float = 0.0

    base = {f.name: getattr(scenario, f.name) for f in dataclasses.fields(Scenario)}
    assert map_key(WithGuests(**base, guests=7.0)) == map_key(scenario)


# ------------------------------------------------------------------------------ disk cache
@pytest.fixture(scope="module")
def cached(scenario, tmp_path_factory):
    """Nodes (2, 1) and (2, 0) computed once with a cache folder: ``(folder, key yaml, node
    (2, 1))``."""
    folder = tmp_path_factory.mktemp("irm_cache")
    yaml = map_key(scenario)
    node = irm_node(yaml, LATTICE, *NODE, folder)
    irm_node(yaml, LATTICE, *END_NODE, folder)
    return folder, yaml, node


def _no_trials(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a trial ran")

    monkeypatch.setattr(reachability, "run_trial", refuse)
    monkeypatch.setattr(reachability, "_empty_world", refuse)


def _copy(folder, tmp_path):
    shutil.copytree(folder, tmp_path / "cache")
    return tmp_path / "cache"


def test_a_node_is_written_once_and_read_back_without_a_trial(cached, monkeypatch):
    folder, yaml, node = cached
    files = sorted((folder / NODE_FOLDER).iterdir())
    assert files == sorted(node_cache_path(folder, node_cache_key(yaml, LATTICE, *n))
                           for n in (NODE, END_NODE))
    _no_trials(monkeypatch)
    # The memo's function itself (as after a cleared lru_cache): the file answers.
    again = irm_node.__wrapped__(yaml, LATTICE, *NODE, folder)
    np.testing.assert_array_equal(again, node)
    assert not again.flags.writeable and again.dtype == node.dtype
    # No cache folder: nothing is read or written (the default).
    with pytest.raises(AssertionError, match="a trial ran"):
        irm_node.__wrapped__(yaml, LATTICE, *NODE)
    assert sorted((folder / NODE_FOLDER).iterdir()) == files


def test_another_process_reads_the_node_without_a_trial(cached):
    folder, _, node = cached
    code = textwrap.dedent(f"""
        import numpy as np
        from grop_drake.planning import reachability as r
        from grop_drake.world.scenario_io import LoadScenario

        def refuse(*a, **k):
            raise SystemExit("a trial ran")

        r.run_trial = r._empty_world = refuse
        lattice = r.IrmLattice(edge_step=0.15, end_step=1.5, end_cap=1.5)
        node = r.irm_node(r.map_key(LoadScenario()), lattice, 2, 1, {str(folder)!r})
        print(int(node.sum()), node.shape)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split()[0] == str(int(node.sum()))


@pytest.mark.parametrize("damage", ["garbage", "truncated", "empty"])
def test_a_corrupt_file_is_recomputed_and_replaced(cached, tmp_path, monkeypatch, damage):
    folder, yaml, node = cached
    cache = _copy(folder, tmp_path)
    path = node_cache_path(cache, node_cache_key(yaml, LATTICE, *NODE))
    good = path.read_bytes()
    path.write_bytes({"garbage": b"not a zip file", "truncated": good[:len(good) // 2],
                      "empty": b""}[damage])
    with monkeypatch.context() as m:
        _no_trials(m)
        with pytest.raises(AssertionError, match="a trial ran"):
            irm_node.__wrapped__(yaml, LATTICE, *NODE, cache)
    if damage == "garbage":  # one recomputation (a trial per reaching pixel: ~1 s)
        np.testing.assert_array_equal(irm_node.__wrapped__(yaml, LATTICE, *NODE, cache), node)
        assert path.read_bytes() == good


def test_a_foreign_file_is_not_used(cached, tmp_path, monkeypatch):
    """Node (2, 1)'s file where node (1, 1)'s belongs, or one whose map has another shape:
    both are refused (a trial is asked for)."""
    folder, yaml, node = cached
    cache = _copy(folder, tmp_path)
    good = node_cache_path(cache, node_cache_key(yaml, LATTICE, *NODE))
    other = node_cache_path(cache, node_cache_key(yaml, LATTICE, 1, 1))
    shutil.copy(good, other)
    _no_trials(monkeypatch)
    with pytest.raises(AssertionError, match="a trial ran"):
        irm_node.__wrapped__(yaml, LATTICE, 1, 1, cache)
    # Another code version's file under this version's name, and this version's file under
    # another version's name.
    monkeypatch.setattr(reachability, "_versions", lambda: ("0.0.0+other", "1.0"))
    elsewhere = node_cache_path(cache, node_cache_key(yaml, LATTICE, *NODE))
    assert elsewhere != good
    shutil.copy(good, elsewhere)
    with pytest.raises(AssertionError, match="a trial ran"):
        irm_node.__wrapped__(yaml, LATTICE, *NODE, cache)
    monkeypatch.undo()
    # The right key with a map of the wrong shape.
    key = node_cache_key(yaml, LATTICE, *NODE)
    reachability._write_node(good, key, np.zeros((3, 3)))
    _no_trials(monkeypatch)
    with pytest.raises(AssertionError, match="a trial ran"):
        irm_node.__wrapped__(yaml, LATTICE, *NODE, cache)


def test_the_evaluator_reads_its_nodes_from_its_cache_folder(scenario, cached, tmp_path,
                                                             monkeypatch):
    folder, yaml, node = cached
    cache = _copy(folder, tmp_path)
    world = TrialWorld(scenario, Environment(seed=0, chairs=(), table=table_geometry(scenario)))
    _no_trials(monkeypatch)
    irm = IrmEvaluator(world, LATTICE, cache_dir=cache)
    np.testing.assert_array_equal(irm.reach_map(SOUTH), node)  # SOUTH is node (2, 1)
    with pytest.raises(AssertionError, match="a trial ran"):
        IrmEvaluator(world, LATTICE, cache_dir=tmp_path / "empty").reach_map(SOUTH)


def test_lattice_weights_never_name_a_zero_weight_node():
    for value, step, top in [(0.45, 0.05, 0.45), (2.0, 0.1, 1.3), (1.3, 0.1, 1.3),
                             (0.0, 0.05, 0.45), (0.12, 0.05, 0.45), (0.3, 0.1, 1.3)]:
        nodes = reachability._lattice_weights(value, step, top)
        assert all(w > 0 for _, w in nodes), (value, nodes)
        assert sum(w for _, w in nodes) == pytest.approx(1.0)
        # The weights interpolate the clamped value.
        assert sum(i * step * w for i, w in nodes) == pytest.approx(min(max(value, 0), top))

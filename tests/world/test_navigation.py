"""Occupancy map from scene geometry, shortest paths and travel time."""

import numpy as np
import pytest

from grop_drake.trials.trial import TrialWorld
from grop_drake.world.navigation import NavigationError
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import ChairPose, Environment
from grop_drake.world.tables import table_geometry


@pytest.fixture(scope="module")
def world():
    s = LoadScenario()
    return TrialWorld(s, Environment(seed=0, chairs=(ChairPose(1.0, -0.9, np.pi / 2),),
                                     table=table_geometry(s)))


def test_map_matches_the_geometry(world):
    occ = world.occupancy
    g = occ.grid
    assert not occ.is_free([0.0, 0.0], inflated=False)       # banquet table
    assert not occ.is_free([2.35, 0.4], inflated=False)      # its corner
    assert occ.is_free([0.0, -0.5], inflated=False)           # just off its edge
    assert not occ.is_free([-1.2, -3.05], inflated=False)    # loading table
    assert not occ.is_free([1.0, -0.9], inflated=False)      # the chair
    # Occupied area of the banquet table is its footprint (4.8 x 0.9) to within a cell.
    xs, ys = np.meshgrid(np.arange(g.nx), np.arange(g.ny), indexing="ij")
    c = g.to_world(np.stack([xs, ys], -1))
    in_table = (np.abs(c[..., 0]) < 2.4) & (np.abs(c[..., 1]) < 0.45)
    assert occ.occupied[in_table].all()
    margin = (np.abs(c[..., 0]) < 2.5) & (np.abs(c[..., 1]) < 0.55)
    near_table = margin & ~in_table & (np.abs(c[..., 0] - 1.0) > 0.5)
    assert occ.occupied[near_table].mean() < 0.7


def test_shortest_paths_go_around_the_table(world):
    nav = world.navigator
    south = np.array([0.0, -0.9])
    north = np.array([0.0, 0.9])
    straight = np.linalg.norm(north - south)
    d = nav.distance(south, north)
    # Around the nearer end: at least 2 * 2.4 m along the table.
    assert d > 2 * 2.4 and d < 2 * 2.4 + 2.5 + straight
    path = nav.plan(south, north)
    assert path is not None and path.length == pytest.approx(d, rel=0.08)
    for p in path.waypoints:
        assert nav.map.is_free(p) or np.linalg.norm(p - south) < 0.1 or np.linalg.norm(
            p - north) < 0.1
    assert path.duration(0.4) == pytest.approx(path.length / 0.4)
    assert nav.travel_time(south, south + [0.5, 0.0], 0.5) == pytest.approx(1.0, abs=0.1)


def test_unreachable_and_bad_queries(world):
    nav = world.navigator
    assert not nav.reachable([0.0, -1.0], [0.0, 0.0])  # into the table
    with pytest.raises(NavigationError, match="outside the map"):
        nav.distance([0.0, -1.0], [50.0, 0.0])
    with pytest.raises(NavigationError, match="finite"):
        nav.distance([0.0, np.nan], [0.0, -1.0])

"""People in postures and floor clutter (``environment.posture_weights``,
``scenario.floor_clutter``; the ``banquet_guests`` family): where the generator puts them, what
their JSON is, and that the arm's checks, the base's map and the camera each see what they
should."""

import dataclasses
import json
from collections import Counter

import numpy as np
import pytest

from grop_drake.trials.trial import FailureReason, TrialWorld, facing_heading, run_trial
from grop_drake.world.camera import TopDownRenderer
from grop_drake.world.scenario import POSTURES, ScenarioError
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import (
    CHAIR_HALF_DEPTH,
    FLOOR_URIS,
    POSTURE_URIS,
    ChairPose,
    Environment,
    FloorItem,
    make_environment,
)

FAMILY = "banquet_guests"


def _family(text=""):
    return LoadScenario(scenario_name=FAMILY, scenario_text=text)


def test_existing_worlds_keep_their_json():
    # No posture field (4-element chairs) and no floor key: the cache keys and datasets of the
    # default world and of banquet_people are what they were before postures existed.
    for name in ("banquet", "banquet_people"):
        env = make_environment(LoadScenario(scenario_name=name), 4)
        d = json.loads(env.to_json())
        assert "floor" not in d and all(len(c) == 4 for c in d["chairs"])
        assert all(c.posture == "upright" for c in env.chairs)
    env = make_environment(LoadScenario(scenario_name="banquet_people"), 4)
    assert any(c.occupied for c in env.chairs)


def test_family_round_trips_and_every_posture_appears():
    s = _family()
    envs = [make_environment(s, k) for k in range(40)]
    for env in envs:
        assert Environment.from_dict(json.loads(env.to_json())) == env
    seated = [c for e in envs for c in e.chairs if c.occupied]
    counts = Counter(c.posture for c in seated)
    assert set(counts) == set(POSTURES)
    weights = s.environment.posture_weights
    for posture, n in counts.items():
        # Binomial over ~150 people: within 4 sigma of the weight.
        p = weights[posture] / sum(weights.values())
        assert abs(n / len(seated) - p) < 4 * np.sqrt(p * (1 - p) / len(seated)) + 1e-9
    assert not any(c.posture != "upright" for e in envs for c in e.chairs if not c.occupied)
    kinds = Counter(f.kind for e in envs for f in e.floor)
    assert kinds["bag"] > 0 and kinds["cart"] > 0


def test_postures_and_clutter_do_not_move_the_chairs():
    plain = _family("{environment: {posture_weights: {upright: 1.0, leaning: 0.0, "
                    "reaching_left: 0.0, reaching_right: 0.0, turned: 0.0, standing: 0.0}}, "
                    "floor_clutter: {bag_probability: 0.0, carts: [0, 0]}}")
    for k in range(5):
        a, b = make_environment(_family(), k), make_environment(plain, k)
        assert [dataclasses.replace(c, posture="upright") for c in a.chairs] == list(b.chairs)
        assert b.floor == () and all(c.posture == "upright" for c in b.chairs)


def test_each_floor_parameter_moves_the_clutter():
    bags = _family("{floor_clutter: {bag_probability: 1.0, carts: [0, 0]}}")
    for k in range(5):
        env = make_environment(bags, k)
        seated = [c for c in env.chairs if c.occupied and c.posture != "standing"]
        assert [f.kind for f in env.floor] == ["bag"] * len(seated)
        for bag, chair in zip(env.floor, seated, strict=True):
            # Behind the chair's back: in the chair frame (+x to the table) at x < -half depth.
            c, s = np.cos(chair.yaw), np.sin(chair.yaw)
            local_x = c * (bag.x - chair.x) + s * (bag.y - chair.y)
            assert local_x < -CHAIR_HALF_DEPTH
    carts = _family("{floor_clutter: {bag_probability: 0.0, carts: [2, 2], "
                    "cart_edge_gap_range: [0.6, 0.6]}}")
    for k in range(5):
        env = make_environment(carts, k)
        cy, hy = env.table.center[1], env.table.half[1]
        assert [f.kind for f in env.floor] == ["cart", "cart"]
        for cart in env.floor:
            assert abs(cart.y - cy) == pytest.approx(hy + 0.6)
            side = np.sign(cart.y - cy)
            # At a seat slot no side chair takes.
            assert not any(abs(ch.x - cart.x) < 0.3 and (ch.y - cy) * side > hy
                           for ch in env.chairs)
    far = make_environment(_family("{floor_clutter: {carts: [2, 2], "
                                   "cart_edge_gap_range: [0.9, 0.9]}}"), 0)
    assert {round(abs(f.y - far.table.center[1]) - far.table.half[1], 6)
            for f in far.floor if f.kind == "cart"} == {0.9}


@pytest.mark.parametrize("text, match", [
    ("{environment: {posture_weights: {slouching: 1.0}}}", "posture_weights"),
    ("{environment: {posture_weights: {upright: -1.0}}}", "posture_weights"),
    ("{environment: {posture_weights: {upright: 0.0}}}", "posture_weights"),
    ("{floor_clutter: {bag_probability: 1.5}}", "bag_probability"),
    ("{floor_clutter: {carts: [3, 1]}}", "carts"),
    ("{floor_clutter: {cart_edge_gap_range: [0.8, 0.5]}}", "cart_edge_gap_range"),
])
def test_bad_parameters_name_the_field(text, match):
    with pytest.raises(ScenarioError, match=match):
        LoadScenario(scenario_text=text)


def test_bad_kinds_are_refused():
    with pytest.raises(ValueError, match="posture"):
        ChairPose(0.0, 0.0, 0.0, True, "slouching")
    with pytest.raises(ValueError, match="kind"):
        FloorItem("suitcase", 0.0, 0.0, 0.0)
    assert set(POSTURE_URIS) == set(POSTURES) and set(FLOOR_URIS) == {"bag", "cart"}


def _one_guest(env, posture, x, edge_gap=0.35, floor=()):
    """The environment's table with one south-side chair at ``x`` (seat centre ``edge_gap``
    from the edge, facing the table) and the given posture."""
    cy, hy = env.table.center[1], env.table.half[1]
    chair = ChairPose(x, cy - hy - edge_gap, np.pi / 2, True, posture)
    return dataclasses.replace(env, chairs=(chair,), tabletop=(), floor=tuple(floor))


def test_every_person_model_parses_and_is_welded_at_its_chair():
    s = _family()
    env = make_environment(s, 0)
    for posture in POSTURES:
        world = TrialWorld(s, _one_guest(env, posture, 0.0))
        plant = world.model.plant
        assert plant.HasModelInstanceNamed("person_0")
        # The model is the posture's file (each has its own geometry).
        assert POSTURE_URIS[posture].rsplit("/", 1)[1] in " ".join(
            str(d.add_model.file) for d in _one_guest(env, posture, 0.0).directives()
            if d.add_model is not None)


def test_arm_checks_see_a_reaching_guests_arm_and_the_map_does_not():
    s = _family()
    env = make_environment(s, 0)
    cx, cy = env.table.center
    hy = env.table.half[1]
    # The guest (south side, facing +y) reaches with the right arm: hand at x +0.72, y -0.50
    # of the chair frame, i.e. world (cx + 0.50, edge + 0.37) at z 0.84, over a neighbour's
    # setting; reached from across the table.
    target = np.array([cx + 0.5, cy - hy + 0.37, env.table.top_z])
    xy = np.array([target[0], cy + hy + 0.3])
    goal = np.array([*xy, facing_heading(xy, target)])
    upright = TrialWorld(s, _one_guest(env, "upright", cx))
    reaching = TrialWorld(s, _one_guest(env, "reaching_right", cx))
    assert run_trial(upright, target, goal, 0, noise=False).success
    out = run_trial(reaching, target, goal, 0, noise=False)
    assert out.reason == FailureReason.UNREACHABLE
    # The reaching arm is above the base's obstacle band: the occupancy maps differ only at
    # the guest's body (the other arm hangs into the band), never out where the hand is.
    occ = upright.occupancy
    differ = np.argwhere(occ.occupied != reaching.occupancy.occupied)
    chair = reaching.environment.chairs[0]
    assert np.all(np.hypot(*(occ.grid.to_world(differ) - [chair.x, chair.y]).T) < 0.4)


def test_base_map_sees_turned_legs_bags_and_carts():
    s = _family()
    env = make_environment(s, 0)
    cx = env.table.center[0]
    base = TrialWorld(s, _one_guest(env, "upright", cx)).occupancy.occupied.sum()
    turned = TrialWorld(s, _one_guest(env, "turned", cx)).occupancy.occupied.sum()
    assert turned > base
    for item in (FloorItem("bag", cx + 1.5, -1.5, 0.0), FloorItem("cart", cx + 1.5, -1.5, 0.0)):
        with_item = TrialWorld(s, _one_guest(env, "upright", cx, floor=[item]))
        assert with_item.occupancy.occupied.sum() > base


def test_camera_sees_a_reaching_arm():
    s = _family()
    env = make_environment(s, 0)
    cx, cy = env.table.center
    target = np.array([cx, cy, env.table.top_z])
    a = TopDownRenderer(s, _one_guest(env, "upright", cx)).render(target).astype(int)
    b = TopDownRenderer(s, _one_guest(env, "reaching_left", cx)).render(target).astype(int)
    changed = np.argwhere(np.abs(a - b).sum(axis=2) > 30)
    assert len(changed) > 0
    # The hand reaches over the table: some changed pixel lies over the table top (columns
    # run along world y; the table spans +-hy about the image centre's column).
    w = a.shape[1]
    half_cols = env.table.half[1] / s.camera.meters_per_pixel
    assert np.any(np.abs(changed[:, 1] - (w - 1) / 2) < half_cols - 1)


def test_scene_drawing_shows_the_floor_clutter():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from grop_drake.visualization.episode import draw_scene

    env = make_environment(_family("{floor_clutter: {bag_probability: 1.0, carts: [2, 2]}}"), 3)
    ax = Figure().subplots()
    draw_scene(ax, env)
    labels = Counter(p.get_label() for p in ax.patches)
    assert labels["floor:bag"] == sum(f.kind == "bag" for f in env.floor) > 0
    assert labels["floor:cart"] == 2

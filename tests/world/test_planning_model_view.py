"""The planning diagram beside the station's, and the Meshcat trial replay."""

import pytest

from grop_drake.station import MakeGropStation
from grop_drake.world.planning_model import MakePlanningDiagram
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import make_environment
from grop_drake.world.tables import ModelError


def test_station_exports_named_ports_and_renders():
    s = LoadScenario()
    env = make_environment(s, 2)
    station = MakeGropStation(s, env, camera=True)
    diagram, plant = station.diagram, station.plant
    assert not hasattr(station, "__iter__")  # attribute access only: no partial unpacking
    for name in ("color_image", "depth_image", "base_pose", "arm_position", "query_object",
                 "body_poses", "contact_results", "state"):
        assert diagram.HasOutputPort(name)
    context = diagram.CreateDefaultContext()
    img = diagram.GetOutputPort("color_image").Eval(context)
    assert img.data.shape == (32, 64, 4)
    # Station and planning diagram are built from the same scenario: same bodies.
    planning = MakePlanningDiagram(s, env)
    assert planning.plant.num_bodies() == plant.num_bodies()
    assert planning.plant.num_positions() == plant.num_positions() == 9


def test_bad_model_directive_names_the_file(tmp_path):
    bad = tmp_path / "broken.sdf"
    bad.write_text("<sdf version='1.9'><model name='x'><link name='l'><visual>")
    text = "{directives: [{add_model: {name: broken, file: 'file://" + str(bad) + "'}}]}"
    s = LoadScenario(scenario_text=text)
    with pytest.raises(ModelError, match="broken.sdf"):
        MakePlanningDiagram(s, None)


def test_view_saves_a_self_contained_replay(tmp_path):
    from grop_drake import view

    out = tmp_path / "trial.html"
    rc = view.main(["--seed", "1", "--target", "0.3,-0.25", "--goal", "0.3,-0.95",
                    "--html", str(out), "--no_wait"])
    assert rc == 0
    html = out.read_text()
    assert len(html) > 100_000 and "<html" in html.lower()
    # The recording is embedded (animation data for the robot's bodies).
    assert "animation" in html.lower()

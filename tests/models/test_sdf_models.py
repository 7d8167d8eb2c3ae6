"""Every shipped model parses strictly, offline, and has the frames/bodies other code relies on."""


# Drake 1.51 (pip wheel): with "package_map" NOT allowed, every default PackageMap (so every
# Parser) throws at construction, because the built-in ``drake_models`` remote has no local
# fallback. Allowing "package_map" only permits *lazy* downloads; none happen because no model
# uses Drake's downloadable drake_models package (checked below).

from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import Capsule, Cylinder, Sphere
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from grop_drake.resources import MakeParser, models_dir

MODELS_DIR = models_dir()

SDF_FILES = sorted(MODELS_DIR.glob("*.sdf"))
DMD_FILES = sorted(MODELS_DIR.glob("*.dmd.yaml"))


def _fresh():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    return plant, scene_graph, MakeParser(plant)


def _load(name):
    plant, scene_graph, parser = _fresh()
    (instance,) = parser.AddModels(str(MODELS_DIR / name))
    return plant, scene_graph, instance


def test_model_files_present():
    names = {p.name for p in SDF_FILES} | {p.name for p in DMD_FILES}
    for required in (
        "ur5e.sdf",
        "robotiq_2f140.sdf",
        "rmp110.sdf",
        "banquet_table.sdf",
        "loading_table.sdf",
        "chair.sdf",
        "person.sdf",
        "plate.sdf",
        "cup.sdf",
        "bowl.sdf",
        "robot.dmd.yaml",
    ):
        assert required in names


@pytest.mark.parametrize("path", SDF_FILES + DMD_FILES, ids=lambda p: p.name)
def test_parses_strictly(path: Path):
    plant, _, parser = _fresh()
    instances = parser.AddModels(str(path))
    assert instances
    plant.Finalize()
    assert plant.num_bodies() > 1


@pytest.mark.parametrize("path", SDF_FILES + DMD_FILES, ids=lambda p: p.name)
def test_no_network_uris(path: Path):
    text = path.read_text()
    assert "drake_models" not in text
    assert "http://" not in text.replace("http://drake.mit.edu", "")
    assert "https://" not in text


def test_malformed_sdf_names_file(tmp_path):
    good = (MODELS_DIR / "cup.sdf").read_text()
    broken = tmp_path / "broken_cup.sdf"
    broken.write_text(good.replace("</link>", "", 1))
    plant, _, parser = _fresh()
    with pytest.raises(RuntimeError, match=r"broken_cup.sdf.*XML_ERROR_MISMATCHED_ELEMENT"):
        parser.AddModels(str(broken))


def test_unknown_element_is_an_error_in_strict_mode(tmp_path):
    good = (MODELS_DIR / "plate.sdf").read_text()
    odd = tmp_path / "odd_plate.sdf"
    odd.write_text(good.replace("<mass>", "<bogus_tag>1</bogus_tag><mass>", 1))
    plant, _, parser = _fresh()
    with pytest.raises(RuntimeError, match=r"odd_plate.sdf.*bogus_tag.*not defined in SDF"):
        parser.AddModels(str(odd))


@pytest.mark.parametrize(
    "name, body, half_x, half_y",
    [("banquet_table.sdf", "table_link", 2.4, 0.45), ("loading_table.sdf", "table_link", 0.6, 0.3)],
)
def test_tables(name, body, half_x, half_y):
    plant, scene_graph, instance = _load(name)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    X_MT = plant.GetFrameByName("top_center", instance).CalcPoseInWorld(context)
    np.testing.assert_allclose(X_MT.translation(), [0, 0, 0.75], atol=1e-12)
    geometries = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(body, instance))
    assert len(geometries) == 1  # one box from the floor to the top: no driving under it
    inspector = scene_graph.model_inspector()
    box = inspector.GetShape(geometries[0])
    np.testing.assert_allclose(
        [box.width(), box.depth(), box.height()], [2 * half_x, 2 * half_y, 0.75]
    )
    np.testing.assert_allclose(inspector.GetPoseInFrame(geometries[0]).translation(), [0, 0, 0.375])


def test_chair_and_person_extents():
    plant, scene_graph, instance = _load("chair.sdf")
    inspector = scene_graph.model_inspector()
    body = plant.GetBodyByName("chair_link", instance)
    tops = []
    for g in plant.GetCollisionGeometriesForBody(body):
        box = inspector.GetShape(g)
        p = inspector.GetPoseInFrame(g).translation()
        tops.append(p[2] + box.height() / 2)
        assert abs(p[1]) + box.depth() / 2 <= 0.225 + 1e-9
        assert abs(p[0]) + box.width() / 2 <= 0.225 + 1e-9
    assert sorted(tops) == pytest.approx([0.45, 0.95])
    plant, scene_graph, instance = _load("person.sdf")
    assert plant.GetCollisionGeometriesForBody(plant.GetBodyByName("person_link", instance))


@pytest.mark.parametrize(
    "name, body, radius, height",
    [
        ("plate.sdf", "plate_link", 0.12, 0.02),
        ("cup.sdf", "cup_link", 0.04, 0.10),
        ("bowl.sdf", "bowl_link", 0.08, 0.06),
    ],
)
def test_objects(name, body, radius, height):
    plant, scene_graph, instance = _load(name)
    plant.Finalize()
    b = plant.GetBodyByName(body, instance)
    assert b.is_floating_base_body()
    assert 0.05 < b.default_mass() < 1.0
    (g,) = plant.GetCollisionGeometriesForBody(b)
    inspector = scene_graph.model_inspector()
    shape = inspector.GetShape(g)
    assert isinstance(shape, Cylinder)
    assert (shape.radius(), shape.length()) == pytest.approx((radius, height))
    # Frame at the bottom centre.
    np.testing.assert_allclose(inspector.GetPoseInFrame(g).translation(), [0, 0, height / 2])


def test_gripper_collision_is_symmetric_about_z():
    plant, scene_graph, instance = _load("robotiq_2f140.sdf")
    inspector = scene_graph.model_inspector()
    body = plant.GetBodyByName("gripper_body", instance)
    for g in plant.GetCollisionGeometriesForBody(body):
        shape = inspector.GetShape(g)
        X_BG = inspector.GetPoseInFrame(g)
        np.testing.assert_allclose(X_BG.translation()[:2], 0, atol=1e-12)
        assert isinstance(shape, Cylinder | Capsule | Sphere)
        if not isinstance(shape, Sphere):
            np.testing.assert_allclose(X_BG.rotation().matrix()[:, 2], [0, 0, 1], atol=1e-12)
            assert X_BG.translation()[2] + shape.length() / 2 < 0.19
    X_BT = plant.GetFrameByName("tcp", instance).GetFixedPoseInBodyFrame()
    np.testing.assert_allclose(
        X_BT.GetAsMatrix4(),
        np.diag([1.0, 1, 1, 1])
        + np.array([[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0.19], [0, 0, 0, 0]]),
        atol=1e-12,
    )

"""Bounds checked before work (issue 19): counts, seeds, grids, YAML size/aliases/nesting,
checkpoint sizes and values, every world checked by every command (tables of positive size,
at a supported yaw, inside the room), never more workers than units. Each refusal is one
line (exit status 2) and comes before anything is written."""

from __future__ import annotations

import time
import zipfile

import pytest

from experiments import collect_dataset as collect_cli
from experiments import fig3_methods
from grop_drake import demo
from grop_drake.evaluation.run import ExecutorSettings, run_units
from grop_drake.evaluation.store import ResultStore
from grop_drake.learning import checkpoint as checkpoint_module
from grop_drake.learning.checkpoint import CheckpointError, load_checkpoint
from grop_drake.resources import default_scenario_file
from grop_drake.trials.trial import check_scenario_world
from grop_drake.world.scenario import ScenarioError
from grop_drake.world.scenario_io import MAX_SCENARIO_BYTES, LoadScenario, scenario_names
from tests.test_cli_faults import TINY_COLLECT, one_line_error

BANQUET_SDF = default_scenario_file().parent / "banquet_table.sdf"


# ---------------------------------------------------------------- flags
@pytest.mark.parametrize("argv, fragment", [
    (["--num_tasks", str(10 ** 12)], "--num_tasks"),
    (["--num_envs", str(10 ** 12)], "--num_envs"),
    (["--seed", str(2 ** 64 + 1)], "--seed"),
    (["--workers", str(10 ** 9)], "--workers"),
])
def test_absurd_counts_are_refused_at_once(argv, fragment, capsys, tmp_path):
    """Before: --num_tasks 10**12 planned for minutes; --seed 2**64+1 was a traceback."""
    out = tmp_path / "run"
    start = time.perf_counter()
    with pytest.raises(SystemExit) as e:
        fig3_methods.main(["--out", str(out), *argv])
    one_line_error(capsys, e.value.code, fragment, "<=")
    assert time.perf_counter() - start < 5 and not out.exists()


def test_the_planning_budget_is_bounded(capsys, tmp_path):
    """Before: --plan_time_limit 1e9 was accepted (and the search ignored SIGTERM)."""
    out = tmp_path / "demo"
    with pytest.raises(SystemExit) as e:
        demo.main(["--out", str(out), "--plan_time_limit", "1e9"])
    one_line_error(capsys, e.value.code, "--plan_time_limit", "at most 3600")
    assert not out.exists()


def test_explicit_targets_are_bounded(capsys, tmp_path):
    """Before: 400 explicit targets were accepted where a count above 16 was refused."""
    many = ";".join(f"{-2 + 0.01 * i:.2f},0.1" for i in range(demo.MAX_EXPLICIT_TARGETS + 1))
    out = tmp_path / "demo"
    assert demo.main(["--out", str(out), f"--targets={many}"]) == 2
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--targets" in line and f"at most {demo.MAX_EXPLICIT_TARGETS}" in line
    assert not out.exists()


@pytest.mark.parametrize("argv, fragment", [
    (["--grid", "100000x100000"], "--grid"),
    (["--seed", str(2 ** 64 + 1)], "--seed"),
])
def test_collect_bounds_its_grid_and_seed(argv, fragment, capsys, tmp_path):
    """Before: --grid 100000x100000 died in a worker; --seed 2**64+1 was a traceback."""
    with pytest.raises(SystemExit) as e:
        collect_cli.main(["--out", str(tmp_path / "ds"), *TINY_COLLECT, *argv])
    one_line_error(capsys, e.value.code, fragment)


def _unit_records(unit):
    return [(unit, {"v": 1})]


def test_never_more_workers_than_units(tmp_path, monkeypatch):
    """Before: --workers 6 spawned 6 processes for 3 tasks."""
    from grop_drake.evaluation import run as run_module

    asked = []
    real = run_module.make_executor

    def spy(kind, workers, scheduler=None):
        asked.append((kind, workers))
        return real("serial", workers)

    monkeypatch.setattr(run_module, "make_executor", spy)
    with ResultStore(tmp_path / "r", {"a": 1}) as store:
        run_units(store, ["u0", "u1", "u2"], ExecutorSettings("process", 6, None, False),
                  fn=_unit_records)
        assert len(store) == 3
    assert asked == [("process", 3)]


# ---------------------------------------------------------------- YAML
def test_scenario_yaml_is_bounded_before_drake_reads_it(tmp_path):
    """Before: a billion-laughs file took 93 s and 2.9 GB, then a traceback; a 50 MB file and
    deeply nested YAML the same."""
    laughs = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    laughs += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 9)]
    bomb = tmp_path / "bomb.scenarios.yaml"
    bomb.write_text("banquet:\n  directives:\n  - add_directives:\n      file: "
                    "package://grop_drake/banquet_hall.dmd.yaml\nlaughs:\n" +
                    "".join(f"  {line}\n" for line in laughs))
    deep = tmp_path / "deep.scenarios.yaml"
    deep.write_text("banquet: " + "[" * 5000 + "]" * 5000 + "\n")
    big = tmp_path / "big.scenarios.yaml"
    big.write_text("banquet: {}\n# " + "x" * MAX_SCENARIO_BYTES + "\n")
    start = time.perf_counter()
    for path, fragment in ((bomb, "aliases"), (deep, "nested deeper"), (big, "bytes")):
        with pytest.raises(ScenarioError, match=fragment):
            LoadScenario(filename=path, scenario_name="banquet")
    for text, fragment in (("{a: [" + "[" * 100 + "]" * 100 + "]}", "nested deeper"),
                           ("{room: [" + "0, " * MAX_SCENARIO_BYTES + "]}", "bytes")):
        # A library call names its argument, not the command line's flag.
        with pytest.raises(ScenarioError, match=f"^scenario_text: .*{fragment}"):
            LoadScenario(scenario_text=text)
    assert time.perf_counter() - start < 5


def test_drakes_rpy_tag_is_accepted_in_scenario_files(tmp_path):
    """Before: ``!Rpy`` was refused in *.scenarios.yaml (PyYAML's safe_load listed the
    names) though yaml_load_typed and --scenario_text accept it."""
    text = default_scenario_file().read_text()
    tagged = text.replace("        translation: [0.8, 0.4, 0.0]",
                          "        translation: [0.8, 0.4, 0.0]\n"
                          "        rotation: !Rpy { deg: [0.0, 0.0, 180.0] }")
    assert tagged != text
    path = tmp_path / "tagged.scenarios.yaml"
    path.write_text(tagged)
    assert "banquet_shifted" in scenario_names(path)
    scenario = LoadScenario(filename=path, scenario_name="banquet_shifted")
    check_scenario_world(scenario)  # a table turned by 180 deg is the same table


# ---------------------------------------------------------------- tables
def _table_world(tmp_path, size="4.8 0.9 0.75", translation="[0.8, 0.4, 0.0]",
                 rotation=""):
    sdf = tmp_path / "table.sdf"
    sdf.write_text(BANQUET_SDF.read_text().replace("<size>4.8 0.9 0.75</size>",
                                                   f"<size>{size}</size>"))
    directives = [
        "{add_model: {name: floor, file: 'package://grop_drake/floor.sdf'}}",
        "{add_weld: {parent: world, child: 'floor::floor_link'}}",
        f"{{add_model: {{name: banquet_table, file: 'file://{sdf}'}}}}",
        f"{{add_weld: {{parent: world, child: 'banquet_table::table_link', X_PC: "
        f"{{translation: {translation}{rotation}}}}}}}",
        "{add_model: {name: loading_table, file: 'package://grop_drake/loading_table.sdf'}}",
        "{add_weld: {parent: world, child: 'loading_table::table_link', X_PC: "
        "{translation: [-1.2, -3.05, 0.0]}}}"]
    return "{directives: [" + ", ".join(directives) + "]}"


@pytest.mark.parametrize("deg, refused", [(30, True), (90, True), (-90, True), (180, False),
                                          (0, False)])
def test_a_rotated_table_weld_is_refused_at_load_time(deg, refused, tmp_path):
    """Only yaw 0 or 180 deg has world-aligned sides: LoadScenario refuses any other weld
    itself (before, the scenario loaded and failed when its world was first built)."""
    text = _table_world(tmp_path, rotation=f", rotation: !Rpy {{deg: [0, 0, {deg}]}}")
    if refused:
        with pytest.raises(ScenarioError, match=r"^directives: table "
                                                r"'banquet_table' is welded rotated"):
            LoadScenario(scenario_text=text)
    else:
        assert LoadScenario(scenario_text=text).banquet_table == "banquet_table"


@pytest.mark.parametrize("kwargs, fragment", [
    ({"size": "0 0.9 0.75"}, "zero or negative size"),
    ({"size": "-4.8 0.9 0.75"}, "zero or negative size"),
    ({"size": "1000 0.9 0.75"}, "does not fit inside the room"),
    ({"translation": "[20.0, 0.4, 0.0]"}, "does not fit inside the room"),
    ({"rotation": ", rotation: !Rpy {deg: [0, 0, 90]}"}, "rotated (yaw 90.0 deg"),
    ({"rotation": ", rotation: !Rpy {deg: [0, 0, 20]}"}, "rotated (yaw 20.0 deg"),
])
def test_impossible_tables_are_refused_by_every_command(kwargs, fragment, capsys, tmp_path):
    """Before: a 1000 m table gave 0.000 / 0.0 s "results", a zero or negative size became a
    1 m cube, a table turned by 90 deg kept world-aligned sides; collect_dataset never
    checked the world at all."""
    text = _table_world(tmp_path, **kwargs)
    with pytest.raises(ScenarioError, match=fragment.replace("(", r"\(")):
        check_scenario_world(LoadScenario(scenario_text=text))
    out = tmp_path / "ds"
    rc = collect_cli.main(["--out", str(out), *TINY_COLLECT, "--scenario_text", text])
    one_line_error(capsys, rc, fragment)
    assert not out.exists()


def test_collect_checks_the_world_before_claiming_the_folder(capsys, tmp_path):
    """Before: robot_start [1e6, 1e6, 0] exited 1 with "--resume" advice and a manifest."""
    out = tmp_path / "ds"
    rc = collect_cli.main(["--out", str(out), *TINY_COLLECT, "--scenario_text",
                           "{robot_start: [1.0e6, 1.0e6, 0.0]}"])
    one_line_error(capsys, rc, "robot_start")
    assert not out.exists()


# ---------------------------------------------------------------- checkpoints
@pytest.mark.parametrize("value, fragment", [(float("nan"), "non-finite"),
                                             (1e30, "beyond")])
def test_checkpoints_with_damaged_weights_are_refused_on_load(value, fragment,
                                                              tiny_checkpoint, tmp_path):
    """Before: NaN or 1e30 weights loaded and failed later with a traceback."""
    import torch

    payload = torch.load(tiny_checkpoint, weights_only=True)
    name = sorted(k for k, v in payload["state_dict"].items() if v.is_floating_point())[0]
    payload["state_dict"][name] = payload["state_dict"][name].clone().fill_(value)
    torch.save(payload, tmp_path / "bad.pt")
    with pytest.raises(CheckpointError, match=f"{name}.*{fragment}"):
        load_checkpoint(tmp_path / "bad.pt")


def test_a_zip_bomb_checkpoint_is_refused_before_allocation(tiny_checkpoint, tmp_path,
                                                            monkeypatch):
    """Before: a zip-bomb checkpoint reached 4.5 GB before refusal. The bound is lowered here
    so the bomb stays small: what is checked is that the unpacked size is read from the
    archive's directory before torch unpacks anything."""
    bomb = tmp_path / "bomb.pt"
    bomb.write_bytes(tiny_checkpoint.read_bytes())
    limit = 2 * bomb.stat().st_size
    with zipfile.ZipFile(bomb, "a", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("archive/data/bomb", bytes(4 * limit))
    assert bomb.stat().st_size < limit
    monkeypatch.setattr(checkpoint_module, "MAX_CHECKPOINT_BYTES", limit)
    monkeypatch.setattr(checkpoint_module.torch, "load", _never)
    with pytest.raises(CheckpointError, match="unpacks to"):
        load_checkpoint(bomb)


def _never(*args, **kwargs):
    raise AssertionError("torch.load ran before the size check")

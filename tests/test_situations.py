"""Every user situation of issue 19 is one line and exit status 2, with nothing lost: a killed
worker, a read-only or full disk, ``view --html`` on a folder. (Input bounds are in
test_input_bounds.py, output folders in test_outputs_owned.py.)"""

from __future__ import annotations

import errno
import os
import re
import tempfile

import pytest

from grop_drake import view
from grop_drake.cli import run_main
from grop_drake.evaluation.run import ExecutorSettings, run_units
from grop_drake.evaluation.store import ResultStore, StudyError
from grop_drake.fileio import OutputWriteError, claim_folder, write_json
from tests.test_cli_faults import one_line_error


def _die_on_second(unit):
    if unit == "u1":
        os._exit(9)  # what the OOM killer or kill -9 leaves behind
    return [(unit, {"v": 1})]


@pytest.mark.slow
def test_a_killed_worker_is_one_line_and_keeps_the_records(tmp_path, capsys):
    """Before: a killed fig3 worker was a BrokenProcessPool traceback."""
    out = tmp_path / "r"

    def body():
        with ResultStore(out, {"a": 1}) as store:
            run_units(store, ["u0", "u1"], ExecutorSettings("process", 1, None, False),
                      fn=_die_on_second)

    one_line_error(capsys, run_main(body), "worker process died", "--resume")
    with ResultStore(out, {"a": 1}, "resume") as store:
        assert store.get("u0") == {"v": 1} and "u1" not in store


@pytest.mark.parametrize("code", [errno.EROFS, errno.ENOSPC, errno.EACCES])
def test_a_failed_write_is_one_line_and_leaves_nothing(code, tmp_path, monkeypatch, capsys):
    """Before: a read-only filesystem was a traceback in five commands."""
    out = claim_folder(tmp_path / "o", "new")

    def mkstemp(*args, **kwargs):
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    with pytest.raises(OutputWriteError) as e:
        write_json(out / "results.json", {"v": 1})
    assert isinstance(e.value, OSError)  # callers that catch OSError still do
    one_line_error(capsys, run_main(lambda: write_json(out / "x.json", {})), os.strerror(code))
    assert not (out / "results.json").exists()


def test_a_full_disk_while_appending_records_keeps_the_earlier_ones(tmp_path, monkeypatch):
    out = tmp_path / "r"
    with ResultStore(out, {"a": 1}) as store:
        store.append("k0", {"v": 0})
        real_fsync = os.fsync

        def fsync(fd):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        monkeypatch.setattr(os, "fsync", fsync)
        with pytest.raises(StudyError, match="No space left.*1 records before it are kept"):
            store.append("k1", {"v": 1})
        monkeypatch.setattr(os, "fsync", real_fsync)
    with ResultStore(out, {"a": 1}, "resume") as store:
        assert store.get("k0") == {"v": 0}


def test_view_html_on_a_folder_is_refused_before_any_work(tmp_path, capsys):
    """Before: a traceback after the whole trial had run."""
    one_line_error(capsys, view.main(["--html", str(tmp_path), "--no_wait", "--quiet"]),
                   "is a folder")


def test_every_help_names_the_installed_command_and_each_default_once(capsys):
    """Before: usage lines said ``python -m experiments.X`` (absent from the wheel), many flags
    read "(default: None) (default: None)" or showed no default, ``grop-drake --help`` had no
    descriptions."""
    import importlib

    from grop_drake.cli import COMMANDS, main

    assert main(["--help"]) == 0
    listing = capsys.readouterr().out
    for name in COMMANDS:
        line = next(x for x in listing.splitlines() if x.strip().startswith(name + " "))
        assert len(line.split(None, 1)[1]) > 10, line  # a description
        with pytest.raises(SystemExit) as e:
            importlib.import_module(COMMANDS[name]).main(["--help"])
        assert e.value.code == 0
        text = capsys.readouterr().out
        assert text.startswith(f"usage: grop-drake {name} "), text[:80]
        assert "python -m experiments" not in text and "(default: None)" not in text
        flat = " ".join(text.split())
        assert not re.search(r"\(default[^()]*(\([^()]*\))?[^()]*\) \(default:", flat), flat
    with pytest.raises(SystemExit):
        importlib.import_module(COMMANDS["train_fcn"]).main(["--help"])
    assert "--patience PATIENCE   (default: 8)" in capsys.readouterr().out

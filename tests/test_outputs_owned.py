"""Outputs owned, not guessed: a folder is ours only when our marker says so,
``--overwrite`` deletes exactly what the marker lists (after every check), no write follows a
symlink out of ``--out``, records carry a run identity and a checksum, the study's lock is
held until its last output, and distinct runs get distinct names."""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import pytest

from experiments import fcn_data_scaling, report
from grop_drake.cli.study import Study, study_main
from grop_drake.errors import UserError
from grop_drake.evaluation.store import ResultStore, StudyError, run_identity
from grop_drake.evaluation.study import StudyPlan
from grop_drake.fileio import (
    OWNER_MARKER,
    FolderLock,
    FolderLockedError,
    OutputFolderError,
    claim_folder,
    owned_files,
    write_json,
    write_text,
)


def _outside(tmp_path):
    victim = tmp_path / "outside" / "victim.txt"
    victim.parent.mkdir()
    victim.write_text("precious")
    return victim


# ---------------------------------------------------------------- the marker
def test_a_folder_with_a_config_json_is_not_ours(tmp_path):
    """Before: --overwrite emptied any folder holding a config.json (src/ lost)."""
    x = tmp_path / "X"
    (x / "src").mkdir(parents=True)
    (x / "config.json").write_text('{"app": 1}')
    (x / "src" / "main.c").write_text("code")
    for mode in ("overwrite", "resume"):
        with pytest.raises(StudyError, match="not created by grop_drake"):
            ResultStore(x, {"a": 1}, mode).open()
    assert (x / "src" / "main.c").read_text() == "code"
    assert (x / "config.json").read_text() == '{"app": 1}'


def test_overwrite_deletes_exactly_what_the_marker_lists(tmp_path):
    out = claim_folder(tmp_path / "o", "new", command="test")
    write_json(out / "a.json", {"v": 1})
    write_text(out / "sub" / "b.md", "b")
    assert owned_files(out) == ["a.json", "sub/b.md"]
    claim_folder(out, "overwrite")
    assert sorted(p.name for p in out.iterdir()) == [OWNER_MARKER]  # sub/ emptied, removed
    assert owned_files(out) == []
    # A file we did not write refuses the overwrite before anything is deleted.
    write_json(out / "a.json", {"v": 2})
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputFolderError, match=r"did not write \(\['notes.txt'\]"):
        claim_folder(out, "overwrite")
    assert json.loads((out / "a.json").read_text()) == {"v": 2}
    assert (out / "notes.txt").read_text() == "mine"
    # An owned folder inside an owned folder (calibrate_world's fcn_*/) is ours too.
    (out / "notes.txt").unlink()
    inner = claim_folder(out / "fcn_1", "new")
    write_json(inner / "rerun.json", {"v": 3})
    claim_folder(out, "overwrite")
    assert not (out / "fcn_1").exists() and not (out / "a.json").exists()
    write_json(out / "a.json", {"v": 2})
    (out / "notes.txt").write_text("mine")
    # new refuses any non-empty folder; resume keeps the list.
    with pytest.raises(OutputFolderError, match="--resume"):
        claim_folder(out, "new")
    claim_folder(out, "resume")
    assert owned_files(out) == ["a.json"]


@pytest.mark.parametrize("kind", ["file", "dangling", "devnull"])
def test_out_that_is_not_a_folder_is_one_line(tmp_path, kind):
    out = tmp_path / "o"
    if kind == "file":
        out.write_text("x")
    elif kind == "dangling":
        out.symlink_to(tmp_path / "nowhere")
    else:
        out = "/dev/null"
    with pytest.raises(UserError, match="dangling|not a folder"):
        claim_folder(out, "new")
    with pytest.raises(UserError, match="dangling|not a folder"):
        FolderLock(out).__enter__()


def test_a_read_only_filesystem_is_one_line(tmp_path, monkeypatch):
    """Before: a traceback (five commands). The tests run as root, which writes into
    read-only folders, so the filesystem's answer is simulated."""
    real_mkdir = Path.mkdir

    def mkdir(self, *args, **kwargs):
        if self.name == "out":
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(self))
        return real_mkdir(self, *args, **kwargs)

    monkeypatch.setattr(Path, "mkdir", mkdir)
    with pytest.raises(OutputFolderError, match="cannot use --out .*Read-only file system"):
        FolderLock(tmp_path / "out").__enter__()
    with pytest.raises(StudyError, match="Read-only file system"):
        ResultStore(tmp_path / "out", {"a": 1}).open()


# ---------------------------------------------------------------- symlinks
def test_writes_never_go_through_or_replace_a_symlink(tmp_path):
    """A symlink planted in --out (or the user's own link) is neither followed nor replaced:
    the write is refused with one line and both the link and its target stay."""
    victim = _outside(tmp_path)
    out = claim_folder(tmp_path / "o", "new")
    (out / "summary.json").symlink_to(victim)
    (out / "figures").symlink_to(victim.parent, target_is_directory=True)
    with pytest.raises(UserError, match="summary.json: it is a symlink"):
        write_json(out / "summary.json", {"ok": True})
    with pytest.raises(UserError, match="figures is a symlink"):
        write_text(out / "figures" / "victim.txt", "overwritten?")
    with pytest.raises(UserError, match="figures is a symlink"):
        write_text(out / "figures" / "new" / "deeper.txt", "x")
    assert victim.read_text() == "precious"
    assert (out / "summary.json").is_symlink() and (out / "figures").is_symlink()
    assert owned_files(out) == []
    assert not (victim.parent / "new").exists()
    # A folder at a file's path is not replaced either.
    (out / "table.json").mkdir()
    with pytest.raises(UserError, match="table.json: it is a folder"):
        write_json(out / "table.json", {})


def test_a_users_symlink_above_a_file_output_is_kept(tmp_path):
    """A marker a few folders above a file output: the user's link on the way
    (proj/data -> ELSEWHERE) is refused, not replaced by an empty folder."""
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    proj = claim_folder(tmp_path / "proj", "new")
    (proj / "data").symlink_to(elsewhere, target_is_directory=True)
    with pytest.raises(UserError, match="data is a symlink"):
        write_text(proj / "data" / "new.md", "report")
    assert (proj / "data").is_symlink() and list(elsewhere.iterdir()) == []


def test_overwrite_refuses_a_listed_file_whose_content_changed(tmp_path):
    """The marker records each file's size and sha256: a user's file saved under a listed
    name is never deleted (before: names only)."""
    out = claim_folder(tmp_path / "o", "new")
    write_json(out / "a.json", {"v": 1})
    write_text(out / "b.md", "bbbb")
    (out / "b.md").write_text("mine")  # same size, other content
    with pytest.raises(OutputFolderError, match="b.md changed since grop_drake wrote it"):
        claim_folder(out, "overwrite")
    assert (out / "b.md").read_text() == "mine" and (out / "a.json").exists()
    (out / "b.md").write_text("bbbb")  # restored: ours again
    claim_folder(out, "overwrite")
    assert not (out / "b.md").exists()


def test_a_nested_output_counts_only_when_the_outer_marker_lists_it(tmp_path):
    """An owned folder the user moved inside another is theirs: --overwrite of the outer one
    refuses (before: any nested marker was trusted and its run deleted)."""
    out = claim_folder(tmp_path / "o", "new")
    write_json(out / "a.json", {"v": 1})
    keepsake = claim_folder(tmp_path / "keepsake_run", "new")
    write_json(keepsake / "results.json", {"v": 2})
    keepsake.rename(out / "keepsake_run")
    with pytest.raises(OutputFolderError, match="did not write"):
        claim_folder(out, "overwrite")
    assert (out / "keepsake_run" / "results.json").exists()
    # Claimed in place, it is listed by the outer marker and goes with it.
    (out / "keepsake_run" / "results.json").unlink()
    (out / "keepsake_run" / OWNER_MARKER).unlink()
    (out / "keepsake_run").rmdir()
    inner = claim_folder(out / "fcn_1", "new")
    write_json(inner / "rerun.json", {"v": 3})
    assert f"fcn_1/{OWNER_MARKER}" in owned_files(out)
    claim_folder(out, "overwrite")
    assert not (out / "fcn_1").exists() and not (out / "a.json").exists()


def test_the_lock_leaves_no_trace(tmp_path):
    """A released lock removes its file, and the folder it created if still empty; a run
    that locked a file removed meanwhile takes the new one (never two holders)."""
    new = tmp_path / "new"
    with FolderLock(new):
        assert (new / FolderLock.NAME).is_file()
    assert not new.exists()
    kept = tmp_path / "kept"
    with FolderLock(kept):
        (kept / "result.txt").write_text("x")
    assert os.listdir(kept) == ["result.txt"]
    mine = tmp_path / "mine"
    mine.mkdir()
    with FolderLock(mine):
        pass
    assert mine.is_dir() and os.listdir(mine) == []  # not created by the lock: kept
    first = FolderLock(kept).__enter__()
    with pytest.raises(FolderLockedError, match="in use"):
        FolderLock(kept).__enter__()
    first.__exit__(None, None, None)
    with FolderLock(kept), pytest.raises(FolderLockedError):
        FolderLock(kept).__enter__()


def test_lock_and_records_never_follow_a_symlink(tmp_path):
    victim = _outside(tmp_path)
    locked = tmp_path / "l"
    locked.mkdir()
    (locked / FolderLock.NAME).symlink_to(victim)
    with pytest.raises(OutputFolderError, match="cannot use"):
        FolderLock(locked).__enter__()
    assert victim.read_text() == "precious"
    with ResultStore(tmp_path / "r", {"a": 1}) as store:
        store.append("k0", {"v": 0})
    (tmp_path / "r" / "records.jsonl").unlink()
    (tmp_path / "r" / "records.jsonl").symlink_to(victim)
    with pytest.raises(StudyError, match="symlink"):
        ResultStore(tmp_path / "r", {"a": 1}, "resume").open()
    assert victim.read_text() == "precious"


# ---------------------------------------------------------------- records
def test_records_carry_a_checksum_and_the_run_identity(tmp_path):
    """Before: an edited record (completion 1.0) and records appended from another seed's run
    were aggregated silently on --resume."""
    out = tmp_path / "r"
    with ResultStore(out, {"seed": 0}) as store:
        store.append("a", {"completion_rate": 0.25})
        store.append("b", {"completion_rate": 0.5})
    path = out / "records.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    item = json.loads(lines[0])
    assert item["run"] == run_identity({"seed": 0}) != run_identity({"seed": 1})
    edited = lines[0].replace("0.25", "1.0")
    path.write_text(edited + lines[1])
    with pytest.raises(StudyError, match="line 1 does not match its checksum"):
        ResultStore(out, {"seed": 0}, "resume").open()
    # Records of another seed's run, appended whole (with a valid checksum of their own).
    other = tmp_path / "other"
    with ResultStore(other, {"seed": 1}) as store:
        store.append("c", {"completion_rate": 1.0})
    path.write_text("".join(lines) + (other / "records.jsonl").read_text())
    with pytest.raises(StudyError, match="line 3 belongs to another run"):
        ResultStore(out, {"seed": 0}, "resume").open()
    path.write_text("".join(lines))
    with ResultStore(out, {"seed": 0}, "resume") as store:
        assert store.get("a") == {"completion_rate": 0.25} and len(store) == 2


# ---------------------------------------------------------------- the study's lock
class _LockProbe(Study):
    """A study with no tasks whose outputs check that the folder is still locked."""

    name = "lock_probe"
    module = "tests.lock_probe"
    figure = "probe.png"
    uses_checkpoint = False

    def __init__(self):
        self.locked_at: list[str] = []

    def plan(self, setup, args):
        return StudyPlan(self.name, [], [])

    def _probe(self, where, out):
        try:
            FolderLock(out).__enter__()
        except FolderLockedError:
            self.locked_at.append(where)

    def results(self, run, args):
        self._probe("results", run.setup.out)
        return {}

    def plot(self, results, path):
        self._probe("plot", path.parent)

    def markdown(self, results, run, info):
        self._probe("markdown", run.setup.out)
        return "# probe\n"


def test_the_study_holds_its_lock_until_the_last_output(tmp_path, capsys):
    """Before: results.json, the figure, run_info.json and results.md were written after the
    lock was released (a concurrent --overwrite mixed two seeds' files)."""
    probe = _LockProbe()
    out = tmp_path / "s"
    assert study_main(probe, ["--out", str(out), "--executor", "serial", "--quiet"]) == 0
    assert probe.locked_at == ["results", "plot", "markdown"]
    with FolderLock(out):  # released at the end
        pass
    assert set(owned_files(out)) >= {"config.json", "records.jsonl", "results.json",
                                     "results.md", "run_info.json"}


# ---------------------------------------------------------------- names and files
def test_distinct_training_sets_get_distinct_run_names(tmp_path):
    """Before: --train a/ds4 b/ds4 named both runs ds4; the first model was overwritten."""
    a, b = tmp_path / "a" / "ds4", tmp_path / "b" / "ds4"
    names = fcn_data_scaling.run_names([str(a), str(b), str(tmp_path / "ds5")])
    assert names == {str(a): "a_ds4", str(b): "b_ds4", str(tmp_path / "ds5"): "ds5"}
    with pytest.raises(UserError, match="twice"):
        fcn_data_scaling.run_names([str(a), str(a / ".." / "ds4")])


def test_report_never_replaces_a_file_without_overwrite(tmp_path, capsys):
    """Before: report --out README.md replaced the user's README."""
    readme = tmp_path / "README.md"
    readme.write_text("mine")
    run = tmp_path / "run"  # the runs are read first, then --out is claimed
    run.mkdir()
    (run / "results.json").write_text('{"experiment": "scale_study"}')
    assert report.main(["--runs", str(run), "--out", str(readme)]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert readme.read_text() == "mine"

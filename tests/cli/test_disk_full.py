"""A full or failing disk: ``atomic_write`` leaves the old file and no temporary one, says so in
one line, and ``stiffflop reproduce`` stops with that line and a folder ``--resume`` continues;
a checkpoint damaged on the disk is refused on ``--resume`` with one line naming it."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import uuid

import pytest

from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.outputs.report import numbers
from stiffflop_learning.experiment.search import history
from stiffflop_learning.experiment.search.history import checkpoint_path
from stiffflop_sim import atomic, cli
from stiffflop_sim.atomic import DiskFullError, atomic_write, atomic_write_text
from stiffflop_sim.errors import UserInputError

DISK_ERRNOS = [errno.ENOSPC, errno.EDQUOT, errno.EIO]


def _leftovers(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def _half_then_fail(code: int):
    """A writer that puts half its text in the file, then fails as a full disk does."""

    def write(tmp: str) -> None:
        with open(tmp, "w") as handle:
            handle.write("x" * 5000)
        raise OSError(code, os.strerror(code))

    return write


@pytest.mark.parametrize("code", DISK_ERRNOS, ids=errno.errorcode.get)
def test_a_write_the_disk_refuses_leaves_the_old_file_and_no_temporary(tmp_path, code):
    target = tmp_path / "result.json"
    target.write_text("old\n")
    with pytest.raises(DiskFullError) as caught:
        atomic_write(target, _half_then_fail(code))
    error = caught.value
    assert isinstance(error, UserInputError) and isinstance(error, OSError)
    assert error.errno == code and error.filename == str(target)
    message = str(error)
    assert "\n" not in message and str(target) in message and errno.errorcode[code] in message
    assert "free space" in message and "--resume" in message
    assert target.read_text() == "old\n"
    assert _leftovers(tmp_path) == []


def test_a_full_disk_seen_only_at_the_flush_is_a_disk_full_error(tmp_path, monkeypatch):
    """Network file systems and quotas often report ENOSPC/EDQUOT only when the data is flushed."""
    target = tmp_path / "result.json"

    def fsync(fd):
        raise OSError(errno.EDQUOT, os.strerror(errno.EDQUOT))

    monkeypatch.setattr(atomic.os, "fsync", fsync)
    with pytest.raises(DiskFullError, match="quota"):
        atomic_write_text(target, "new\n")
    assert not target.exists() and _leftovers(tmp_path) == []


def test_other_errors_of_a_write_are_not_called_a_full_disk(tmp_path):
    target = tmp_path / "result.json"
    with pytest.raises(PermissionError) as caught:
        atomic_write(target, _half_then_fail(errno.EACCES))
    assert not isinstance(caught.value, DiskFullError)
    with pytest.raises(ZeroDivisionError):  # a bug in the writer keeps its own exception
        atomic_write(target, lambda tmp: 1 / 0)
    assert not target.exists() and _leftovers(tmp_path) == []


@pytest.fixture
def small_disk(tmp_path):
    """A 64 kB tmpfs (mounting needs root and may be forbidden in a container: then skip)."""
    mount = tmp_path / "disk"
    mount.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({done.stderr.strip() or done.returncode})")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=True)


def test_a_real_full_disk_leaves_the_old_file_and_no_temporary(small_disk):
    target = small_disk / "checkpoint.json"
    atomic_write_text(target, "old\n")
    with pytest.raises(DiskFullError, match="no space left") as caught:
        atomic_write_text(target, "y" * 200_000)  # 200 kB on a 64 kB disk
    assert caught.value.errno == errno.ENOSPC
    assert target.read_text() == "old\n" and _leftovers(small_disk) == []
    atomic_write_text(target, "new\n")  # the space was given back
    assert target.read_text() == "new\n"


# ---- stiffflop reproduce ----------------------------------------------------------------------
ARGS = [
    "--evaluator",
    "kinematic",
    "--runs",
    "1",
    "--iterations",
    "3",
    "--method",
    "rwr",
    "--workers",
    "1",
    "--no-video",
    "--quiet",
]


def _reproduce(out, *extra) -> int:
    return cli.main(["reproduce", "--out", str(out), *ARGS, *extra])


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("uninterrupted")
    assert _reproduce(out) == 0
    return json.loads((out / "report.json").read_text())


def _one_error_line(capsys) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("stiffflop: error: "), lines
    return lines[0]


def test_a_full_disk_at_a_checkpoint_ends_reproduce_in_one_line_and_resume_finishes(
    tmp_path, monkeypatch, capsys, uninterrupted
):
    real = history.atomic_write_text
    writes = []

    def full_after_the_first(path, text):
        writes.append(path)
        if len(writes) == 1:
            return real(path, text)
        return atomic_write(path, _half_then_fail(errno.ENOSPC))  # the real atomic write

    monkeypatch.setattr(history, "atomic_write_text", full_after_the_first)
    assert _reproduce(tmp_path) == 2  # UserInputError's exit (stiffflop_sim.cli)
    line = _one_error_line(capsys)
    path = checkpoint_path(tmp_path, "rwr", 0)
    assert f"cannot write {path}" in line and "no space left" in line and "--resume" in line
    first = json.loads(path.read_text())  # the checkpoint written before the disk filled
    assert len(first["history"]["rewards"]) == ExperimentConfig().n_initial  # the initial batch
    assert _leftovers(path.parent) == []
    monkeypatch.setattr(history, "atomic_write_text", real)  # space freed
    assert _reproduce(tmp_path, "--resume") == 0
    resumed = json.loads((tmp_path / "report.json").read_text())
    assert numbers(resumed) == numbers(uninterrupted)


def test_a_damaged_checkpoint_is_refused_on_resume_naming_it(tmp_path, capsys, uninterrupted):
    """Cut short (an older, non-atomic writer; a copy cut short) or garbled (a failing disk);
    the property tests of the reader (test_readers_property.py) cover every other damage."""
    assert _reproduce(tmp_path, "--iterations", "1") == 0
    path = checkpoint_path(tmp_path, "rwr", 0)
    content = path.read_bytes()
    for damaged in (content[: len(content) // 2], b"\x00\xff" * 9):
        path.write_bytes(damaged)
        assert _reproduce(tmp_path, "--resume") == 2
        line = _one_error_line(capsys)
        assert f"checkpoint {path}" in line and "delete it" in line, line
    path.unlink()  # as the line says: that run again from its seed, the same numbers
    assert _reproduce(tmp_path, "--resume") == 0
    assert numbers(json.loads((tmp_path / "report.json").read_text())) == numbers(uninterrupted)


def test_a_temporary_file_left_by_a_kill_does_not_stop_a_resume(tmp_path, uninterrupted):
    assert _reproduce(tmp_path, "--iterations", "1") == 0
    path = checkpoint_path(tmp_path, "rwr", 0)
    stray = path.parent / f".{path.name}.{uuid.uuid4().hex[:8]}.tmp"  # atomic_write's name
    stray.write_text('{"format": "stiffflop-exp')  # a kill -9 in the middle of a write
    assert _reproduce(tmp_path, "--resume") == 0
    assert numbers(json.loads((tmp_path / "report.json").read_text())) == numbers(uninterrupted)

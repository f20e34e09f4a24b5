"""The one check of where a command will write, made before any work starts.

Every command that writes files calls ``out_folder`` (a folder and the files it will put
there) or ``out_file`` (one file) first.  Both refuse, as a ``UserInputError`` of one line:

- a folder that is a file, or a file that is a folder;
- files of the command already there, unless ``force``;
- a place that cannot be written: the check creates what is missing, writes and deletes a
  probe file, and removes the folders it created, so a refused or later-interrupted command
  leaves nothing behind, and a simulation is never run only to fail on its first write
  (``--out /sys/x``, a read-only mount, a folder of another user).
"""

from __future__ import annotations

import os
import pathlib
import tempfile

from stiffflop_sim.errors import UserInputError

__all__ = ["check_writable", "out_file", "out_folder"]


def check_writable(folder: str | os.PathLike, option: str = "--out") -> pathlib.Path:
    """Raise ``UserInputError`` unless files can be created in ``folder`` (made if missing;
    what this makes is removed again)."""
    folder = pathlib.Path(folder)
    created = []
    try:
        missing = folder
        while not missing.exists():
            created.append(missing)
            if missing.parent == missing:
                break
            missing = missing.parent
        if not missing.is_dir():
            raise UserInputError(f"{option} {folder}: {missing} is a file, not a folder")
        for path in reversed(created):
            path.mkdir()
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".write-test.")
        os.close(fd)
        os.unlink(probe)
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise UserInputError(f"{option} {folder} is not writable ({reason})") from None
    finally:
        for path in created:  # innermost first
            try:
                path.rmdir()
            except OSError:
                pass  # never made, or something else put files there meanwhile
    return folder


def out_folder(path, files=(), force: bool = False, option: str = "--out") -> pathlib.Path:
    """The output folder ``path``, checked: a folder (or nothing yet), writable, and holding
    none of ``files`` unless ``force``.  It is created when the first file is written."""
    folder = pathlib.Path(path)
    if folder.exists() and not folder.is_dir():
        raise UserInputError(f"{option} {folder} is a file; {option} names a folder")
    present = [name for name in files if (folder / name).exists()]
    if present and not force:
        raise UserInputError(
            f"{option} {folder} already holds {', '.join(present)}; choose another folder or "
            "pass --force to overwrite"
        )
    return check_writable(folder, option)


def out_file(path, force: bool = False, option: str = "--out") -> pathlib.Path:
    """The output file ``path``, checked: not a folder, not there unless ``force``, and its
    folder writable."""
    path = pathlib.Path(path)
    if path.is_dir():
        raise UserInputError(f"{option} {path} is a folder; {option} names a file")
    if path.exists() and not force:
        raise UserInputError(f"{option} {path} exists; choose another name or pass --force")
    check_writable(path.parent if str(path.parent) else pathlib.Path("."), option)
    return path

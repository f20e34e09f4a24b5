"""Atomic file writes: a kill at any moment leaves the old file or the new one, never half.

Every result the project writes (run records, summaries, calibration, study and
experiment outputs, checkpoints) goes through ``atomic_write``: the content is
written to a temporary file in the same folder, flushed to the disk (``fsync``), then
``os.replace``d over the target, which POSIX guarantees to be atomic.  A write that fails
(a full disk, a kill, an error in the writer) removes its temporary file and leaves the
target as it was; a full disk or a failing one (``DISK_ERRORS``) is a ``DiskFullError``, one
line naming the file and saying how to go on.

``read_npz`` is the other side of the ``.npz`` files: the one way the project reads an
archive a user may hand it, never unpickling anything.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import tempfile
import zipfile
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from stiffflop_sim.errors import UserInputError

__all__ = [
    "DISK_ERRORS",
    "DiskFullError",
    "atomic_write",
    "atomic_write_json",
    "atomic_write_npz",
    "atomic_write_text",
    "read_npz",
]

# the errors of a write that say the disk, not the program, is at fault: no space left, the
# user's quota exhausted, or the device failing (what a full network or USB disk often gives)
DISK_ERRORS = {
    errno.ENOSPC: "no space left on the device",
    errno.EDQUOT: "the disk quota is exhausted",
    errno.EIO: "an I/O error on the device (a full or failing disk)",
}


class DiskFullError(UserInputError, OSError):
    """A write refused by the disk (``DISK_ERRORS``); the target was left as it was.

    A ``UserInputError`` so that the command line prints it as one line (the user, not the
    program, can fix it), and an ``OSError`` (``errno`` set) so that code which tolerates an
    unwritable file (a cache) still does."""

    def __init__(self, path: Path, code: int):
        self.message = (
            f"cannot write {path}: {DISK_ERRORS[code]} ({errno.errorcode[code]}); the file "
            "was left as it was and nothing half-written remains: free space, then run the "
            "command again (stiffflop reproduce: add --resume to continue from its checkpoints)"
        )
        super().__init__(self.message)
        self.errno, self.filename = code, str(path)

    def __str__(self) -> str:  # the message, not OSError's "[Errno 28] None: path"
        return self.message


def atomic_write(path: str | os.PathLike, write: Callable[[str], object]) -> Path:
    """Call ``write(tmp_path)`` to fill a temporary file, then move it onto ``path``.

    On any failure the temporary file is removed and ``path`` keeps its old content (or stays
    absent); a failure of the disk (``DISK_ERRORS``) is raised as ``DiskFullError``."""
    path = Path(path)
    try:
        return _replace(path, write)
    except OSError as error:
        if error.errno in DISK_ERRORS and not isinstance(error, DiskFullError):
            raise DiskFullError(path, error.errno) from error
        raise


def _replace(path: Path, write: Callable[[str], object]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    try:
        write(tmp)
        # on the disk before the rename, so that a crash of the machine too leaves the old
        # file or the new one (and a full disk that only says so at the flush is seen here)
        with open(tmp, "rb+") as handle:
            _fsync(handle.fileno())
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; results are ordinary files
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _fsync(fd: int) -> None:
    """``os.fsync``, except where the file system has none (EINVAL, ENOTSUP: some FUSE and
    special file systems): the write then is as durable as that file system makes it."""
    try:
        os.fsync(fd)
    except OSError as error:
        if error.errno not in (errno.EINVAL, errno.ENOTSUP):
            raise


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    return atomic_write(path, lambda tmp: Path(tmp).write_text(text))


def atomic_write_json(path: str | os.PathLike, blob) -> Path:
    return atomic_write_text(path, json.dumps(blob, indent=2) + "\n")


def atomic_write_npz(path: str | os.PathLike, **arrays) -> Path:
    def write(tmp: str) -> None:
        with open(tmp, "wb") as handle:
            np.savez_compressed(handle, **arrays)

    return atomic_write(path, write)


# ---- reading .npz archives ------------------------------------------------------------------
# what a damaged archive raises while it is read: zipfile's own error, a damaged deflate stream
# (zlib), a member cut short (EOFError), a bad .npy header (ValueError) or the file itself
NPZ_READ_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, ValueError, OSError)
NPZ_METHODS = (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED)  # what numpy's savez writes
NPY_VERSIONS = ((1, 0), (2, 0))  # the .npy headers numpy writes for arrays without field names
ENCRYPTED = 0x1 | 0x40  # zip flag bits: encrypted, strongly encrypted


def read_npz(path: str | os.PathLike, prefix: str) -> dict[str, np.ndarray]:
    """Every array of the ``.npz`` archive ``path`` ({key: array}), read in full.

    Anything that is not an archive of ``.npy`` arrays is refused with one ``UserInputError``
    line, ``prefix`` + "not a readable .npz archive (why)": not a zip file, a truncated or
    damaged one, a member that is not a ``.npy`` array, or is encrypted, compressed otherwise
    than numpy does, or declares more data than it holds, and an array of Python objects (a
    pickle: refused from its header, never loaded, stricter than ``np.load(allow_pickle=
    False)``).  The caller checks keys, dtypes and shapes."""
    try:
        with _unsupported_is_damage(), zipfile.ZipFile(path) as archive:
            arrays = {}
            for info in archive.infolist():
                key = _member_key(info)
                if key in arrays:
                    raise ValueError(f"it holds the array {key!r} twice")
                arrays[key] = _read_member(archive, info, key)
            return arrays
    except NPZ_READ_ERRORS as error:
        raise UserInputError(f"{prefix}not a readable .npz archive ({_one_line(error)})") from error


@contextlib.contextmanager
def _unsupported_is_damage():
    """zipfile's NotImplementedError (a zip version, compression or encryption it cannot read,
    as a damaged header may claim) as a ValueError: a property of the file, not a bug."""
    try:
        yield
    except NotImplementedError as error:
        raise ValueError(f"a zip feature this reader does not read: {error}") from error


def _member_key(info: zipfile.ZipInfo) -> str:
    if not info.filename.endswith(".npy"):
        raise ValueError(f"its member {info.filename!r} is not a .npy array")
    if info.flag_bits & ENCRYPTED:
        raise ValueError(f"its member {info.filename!r} is encrypted")
    if info.compress_type not in NPZ_METHODS:
        raise ValueError(
            f"its member {info.filename!r} is compressed with zip method {info.compress_type}; "
            "numpy writes stored or deflated members"
        )
    return info.filename[: -len(".npy")]


def _read_member(archive: zipfile.ZipFile, info: zipfile.ZipInfo, key: str) -> np.ndarray:
    fmt = np.lib.format
    with archive.open(info) as member:
        version = fmt.read_magic(member)
        if version not in NPY_VERSIONS:
            raise ValueError(f"{key!r} has .npy format version {version}")
        read_header = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
        shape, fortran, dtype = read_header(member)
        if dtype.hasobject:
            raise ValueError(f"{key!r} is an array of Python objects (a pickle, not loaded)")
        size = math.prod(shape) * dtype.itemsize
        left = info.file_size - member.tell()
        if size != left:
            raise ValueError(f"{key!r} declares {size} bytes of data and holds {left}")
        data = bytearray(member.read(size))  # writable, as np.load's arrays are
        if len(data) != size or member.read(1):  # reading to the end checks the CRC
            raise ValueError(f"{key!r} holds other than the {size} bytes it declares")
    order = "F" if fortran else "C"
    return np.frombuffer(data, dtype=dtype, count=math.prod(shape)).reshape(shape, order=order)


def _one_line(error: BaseException) -> str:
    return " ".join(str(error).split()) or type(error).__name__

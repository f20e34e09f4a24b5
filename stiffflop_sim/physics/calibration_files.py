"""Where the identified chamber map is kept: the committed files, the per-user cache, I/O.

``load_or_identify`` returns the committed calibration if it matches the model, else the
cached one, else identifies the map on the physics (``identify.identify``) and caches it.
The files are JSON (``ChamberMap.to_json``), written atomically so that a kill never leaves
half a file, and not rewritten when they hold the same map (``write_calibration``:
``stiffflop calibrate --write`` on an unchanged model leaves the bytes as they were); an
unreadable file warns, naming it, and the map is identified again.  Kept apart
from the map (``calibration``) and the identification (``physics.identify``): this is file
handling only; every name stays importable from ``calibration``.
"""

from __future__ import annotations

import json
import os
import pathlib
import warnings

import mujoco
import numpy as np

from stiffflop_sim.atomic import atomic_write_json
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.model import resources
from stiffflop_sim.model.resources import CALIBRATION_JSON
from stiffflop_sim.physics import identify as identify_module
from stiffflop_sim.physics.calibration import ChamberMap
from stiffflop_sim.physics.layout import ArmLayout, model_fingerprint

__all__ = [
    "COMMITTED_CALIBRATION",
    "load_or_identify",
    "read_calibration",
    "same_map",
    "write_calibration",
]

COMMITTED_CALIBRATION = CALIBRATION_JSON  # the committed model's map, shipped as package data


def _cache_dir() -> pathlib.Path:
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(root) / "stiffflop"


def read_calibration(path: pathlib.Path) -> ChamberMap:
    """The map stored in ``path``; ``UserInputError``, one line naming the file, if there is
    none or it is not such a map (unreadable, not UTF-8 JSON, ``ChamberMap.from_json``'s
    checks: fields, JSON types, shapes, finite and positive values)."""
    path = pathlib.Path(path)
    try:
        blob = json.loads(path.read_bytes().decode("utf-8"))
        return ChamberMap.from_json(blob)
    except FileNotFoundError:
        raise UserInputError(f"calibration file {path} does not exist") from None
    except (OSError, ValueError) as exc:  # JSONDecodeError, UnicodeDecodeError: ValueErrors
        reason = " ".join(str(exc).split())
        raise UserInputError(
            f"calibration file {path} is unreadable ({type(exc).__name__}: {reason})"
        ) from exc


def _read(path: pathlib.Path, *, missing_ok: bool) -> ChamberMap | None:
    """The map stored in ``path``, or None (with a warning naming the file) if it is unusable.

    A missing file is silent when ``missing_ok`` (a cache miss); a file that exists but cannot
    be read or parsed (truncated, hand-edited, a missing field: ``read_calibration``) warns, so
    that a corrupt file costs an identification that the user can see and not a silent one
    every run.
    """
    if not path.exists():
        if not missing_ok:
            warnings.warn(
                f"calibration file {path} does not exist; identifying the chamber map again",
                stacklevel=3,
            )
        return None
    try:
        return read_calibration(path)
    except UserInputError as exc:
        warnings.warn(f"{exc}; identifying the chamber map again", stacklevel=3)
        return None


# When two maps are the same map: the identification settles the physics and fits the
# response by least squares (BLAS), whose last bits differ between CPUs and BLAS builds.
# Measured: a fresh identification of the committed model (x86_64 Linux, 2 CPUs, NumPy 2.4.6)
# differs from models/stiffflop/calibration.json by 1.3e-16 (bend_stiffness) and 2.4e-13
# (bend_stiffness3, the small cubic coefficient of a two-term fit) relative, the rest bit for
# bit.  SAME_RTOL = 1e-9 is 4000x that spread and 1000x below the 1e-6 by which the test of
# the committed file calls a fresh map current (tests/control/test_controller.py), so a change
# of the identification itself still rewrites the file.  SAME_ATOL = 1e-15 (in each field's SI unit)
# is for values that are rounding noise themselves: the axial fit is exact on a linear spring
# and its rms residual, 6e-18 m, is noise (1e-15 m is a femtometre; every other nonzero value
# of the map is >= 1e-5).  Compared as |a - b| <= SAME_ATOL + SAME_RTOL |b| (np.allclose).
SAME_RTOL = 1e-9
SAME_ATOL = 1e-15


def same_map(a: ChamberMap, b: ChamberMap) -> bool:
    """Whether ``a`` and ``b`` are the same identification: the same fingerprint and fields,
    every number of ``a`` within ``SAME_ATOL + SAME_RTOL |b|`` of ``b``'s."""
    left, right = a.to_json(), b.to_json()
    if left.keys() != right.keys() or left["fingerprint"] != right["fingerprint"]:
        return False
    for name in left:
        if name == "fingerprint":
            continue
        x, y = left[name], right[name]
        if isinstance(x, dict):
            if not isinstance(y, dict) or x.keys() != y.keys():
                return False
            pairs = [(np.asarray(x[k], float), np.asarray(y[k], float)) for k in x]
        else:
            pairs = [(np.asarray(x, float), np.asarray(y, float))]
        for u, v in pairs:
            if u.shape != v.shape or not np.allclose(u, v, rtol=SAME_RTOL, atol=SAME_ATOL):
                return False
    return True


def write_calibration(cmap: ChamberMap, path: pathlib.Path) -> bool:
    """Write ``cmap`` to ``path`` atomically (temp file + rename: a kill never leaves half a
    file), unless ``path`` already holds the same map (``same_map``): then its bytes are kept,
    so identifying an unchanged model again leaves the file as it was.  Returns whether it
    wrote."""
    path = pathlib.Path(path)
    if path.is_file():
        try:
            if same_map(read_calibration(path), cmap):
                return False
        except UserInputError:
            pass  # an unreadable file is replaced
    atomic_write_json(path, cmap.to_json())
    return True


def load_or_identify(model: mujoco.MjModel, *, cache: bool = True) -> ChamberMap:
    """The committed calibration if it matches ``model``, else the cache, else identify.

    Committed: ``models/stiffflop/calibration.json``, or the one in the shipped folder of the
    model's module count (``resources.calibration_json``).  The cache file is
    ``calibration-{fingerprint[:16]}.json``; an unreadable committed or cached file warns
    (naming it) and the map is identified again (and re-cached).
    """
    fingerprint = model_fingerprint(model)
    n_modules = ArmLayout(model).n_modules
    path = COMMITTED_CALIBRATION
    if n_modules != resources.DEFAULT_MODULES and n_modules in resources.shipped_module_counts():
        path = resources.calibration_json(n_modules)
    committed = _read(path, missing_ok=False)
    if committed is not None and committed.fingerprint == fingerprint:
        return committed
    cached_path = _cache_dir() / f"calibration-{fingerprint[:16]}.json"
    if cache:
        cached = _read(cached_path, missing_ok=True)
        if cached is not None and cached.fingerprint == fingerprint:
            return cached
        if cached is not None:  # a 16-hex-digit prefix collision, or a file copied by hand
            warnings.warn(
                f"calibration file {cached_path} belongs to another model (fingerprint "
                f"{cached.fingerprint[:16]}...); identifying the chamber map again",
                stacklevel=2,
            )
    # looked up in ``calibration``, the name's public home, at call time: a caller (a test)
    # that substitutes ``identify_module.identify`` substitutes the one used here
    cmap = identify_module.identify(model)
    if cache:
        try:
            write_calibration(cmap, cached_path)
        except OSError:
            pass  # a read-only home is not an error: we just identify next time too
    return cmap

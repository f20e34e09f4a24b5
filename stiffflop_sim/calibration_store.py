"""Where the identified chamber map is kept: the committed files, the per-user cache, I/O.

``load_or_identify`` returns the committed calibration if it matches the model, else the
cached one, else identifies the map on the physics (``calibration.identify``) and caches it.
The files are JSON (``ChamberMap.to_json``), written atomically so that a kill never leaves
half a file; an unreadable file warns, naming it, and the map is identified again.  Kept apart
from the map (``calibration``) and the identification (``calibration_identify``): this is file
handling only; every name stays importable from ``calibration``.
"""

from __future__ import annotations

import json
import os
import pathlib
import warnings

import mujoco

from . import calibration, resources
from .atomic import atomic_write_json
from .calibration import ChamberMap
from .resources import CALIBRATION_JSON
from .robot import ArmLayout, model_fingerprint

__all__ = ["COMMITTED_CALIBRATION", "load_or_identify", "write_calibration"]

COMMITTED_CALIBRATION = CALIBRATION_JSON  # the committed model's map, shipped as package data


def _cache_dir() -> pathlib.Path:
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(root) / "stiffflop"


def _read(path: pathlib.Path, *, missing_ok: bool) -> ChamberMap | None:
    """The map stored in ``path``, or None (with a warning naming the file) if it is unusable.

    A missing file is silent when ``missing_ok`` (a cache miss); a file that exists but cannot
    be read or parsed (truncated, hand-edited, a missing field) warns, so that a corrupt file
    costs an identification that the user can see and not a silent one every run.
    """
    try:
        return ChamberMap.from_json(json.loads(path.read_text()))
    except FileNotFoundError:
        if not missing_ok:
            warnings.warn(
                f"calibration file {path} does not exist; identifying the chamber map again",
                stacklevel=3,
            )
        return None
    except (OSError, ValueError, TypeError) as exc:  # JSONDecodeError is a ValueError
        warnings.warn(
            f"calibration file {path} is unreadable ({type(exc).__name__}: {exc}); "
            "identifying the chamber map again",
            stacklevel=3,
        )
        return None


def write_calibration(cmap: ChamberMap, path: pathlib.Path) -> None:
    """Write atomically (temp file + rename), so a kill never leaves half a file."""
    atomic_write_json(path, cmap.to_json())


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
    # that substitutes ``calibration.identify`` substitutes the one used here
    cmap = calibration.identify(model)
    if cache:
        try:
            write_calibration(cmap, cached_path)
        except OSError:
            pass  # a read-only home is not an error: we just identify next time too
    return cmap

"""Where the shipped model files live: ``models/stiffflop`` (and ``models/stiffflop_k{K}``) as
package data.

The source of the model is the top-level ``models/`` folder (menagerie style): the two-module
STIFF-FLOP, the robot of the paper and the default everywhere, in ``models/stiffflop/``, and
arms of another module count K, generated and calibrated by ``stiffflop model --modules K``,
each in its own folder ``models/stiffflop_k{K}/`` beside it (the paper's kinematics is written
for any K; only the folder name says which arm it is, the files inside have the same names).
The wheel ships ``models/`` as the package ``stiffflop_sim._models`` (``pyproject.toml`` maps
that package to ``models/``), and every reader goes through ``importlib.resources``, so the
files are found in a source checkout, an editable install and an installed wheel alike.

The paths are plain ``pathlib.Path`` objects: MuJoCo opens files by name (``scene.xml``
includes ``stiffflop.xml`` relative to itself), so the package must be installed unzipped, as
pip always installs wheels.
"""

from __future__ import annotations

import importlib.resources
import pathlib

from stiffflop_sim.errors import UserInputError
from stiffflop_sim.params import DEFAULT, RobotParams

__all__ = [
    "CALIBRATION_JSON",
    "DEFAULT_MODULES",
    "MODEL_DIR",
    "ROBOT_XML",
    "SCENE_XML",
    "calibration_json",
    "check_module_count",
    "max_module_count",
    "model_dir",
    "model_folder_name",
    "scene_xml",
    "shipped_module_counts",
]

DEFAULT_MODULES = 2  # the STIFF-FLOP of the paper: params.RobotParams.n_modules
_SOURCE_MODELS = pathlib.Path(__file__).resolve().parents[2] / "models"


def _models_root() -> pathlib.Path:
    """``stiffflop_sim._models`` as a directory on disk.

    Falls back to the source folder beside this package when ``stiffflop_sim._models`` is not
    importable: a checkout put on ``sys.path`` by hand, or an editable install made before
    ``pyproject.toml`` mapped the package (``scripts/setup.sh`` re-installs it).
    """
    try:
        folder = importlib.resources.files("stiffflop_sim._models")
    except ModuleNotFoundError:
        return _SOURCE_MODELS
    if not isinstance(folder, pathlib.Path):  # e.g. a zip import: MuJoCo needs real files
        raise RuntimeError(
            f"the model files are at {folder}, not in a folder on disk; "
            "install stiffflop-sim with pip (unzipped)"
        )
    return folder


def _check_modules(n_modules) -> int:
    if isinstance(n_modules, bool) or not isinstance(n_modules, int) or n_modules < 1:
        raise UserInputError(f"n_modules={n_modules!r}; must be an integer >= 1")
    return n_modules


def max_module_count(params: RobotParams = DEFAULT) -> int:
    """The most modules an arm of ``params``' modules may have: straight and fully elongated,
    it must stay above the floor ``sim.mount_height`` below the mount."""
    return int(params.sim.mount_height / params.module.max_length - 1e-9)


def check_module_count(n_modules) -> int:
    """``n_modules`` as an int, or a ``UserInputError`` naming the allowed range."""
    k = _check_modules(n_modules)
    limit = max_module_count()
    if k > limit:
        raise UserInputError(
            f"--modules {k}: the fully elongated arm ({k * DEFAULT.module.max_length:.2f} m) "
            f"would reach the floor {DEFAULT.sim.mount_height:.2f} m below the mount; allowed: "
            f"--modules 1 to {limit}"
        )
    return k


def model_folder_name(n_modules: int = DEFAULT_MODULES) -> str:
    """``stiffflop`` for the two-module arm, ``stiffflop_k{K}`` for K modules."""
    k = _check_modules(n_modules)
    return "stiffflop" if k == DEFAULT_MODULES else f"stiffflop_k{k}"


def model_dir(n_modules: int = DEFAULT_MODULES) -> pathlib.Path:
    """The model folder of the K-module arm (it may not exist: see ``shipped_module_counts``)."""
    return _models_root() / model_folder_name(n_modules)


def scene_xml(n_modules: int = DEFAULT_MODULES) -> pathlib.Path:
    """``scene.xml`` of the K-module arm; a UserInputError names the command that makes it."""
    path = model_dir(n_modules) / "scene.xml"
    if not path.is_file():
        check_module_count(n_modules)  # a K that no model can have: say so, not 'generate it'
        shipped = ", ".join(map(str, shipped_module_counts()))
        raise UserInputError(
            f"n_modules={n_modules}: no model folder {path.parent} (shipped: {shipped} "
            f"modules); generate it with 'stiffflop model --modules {n_modules}'"
        )
    return path


def calibration_json(n_modules: int = DEFAULT_MODULES) -> pathlib.Path:
    """``calibration.json`` of the K-module arm's folder."""
    return model_dir(n_modules) / "calibration.json"


def shipped_module_counts() -> list[int]:
    """Module counts K whose model folder holds a scene, ascending."""
    root = _models_root()
    counts = []
    for folder in root.iterdir() if root.is_dir() else ():
        name = folder.name
        if name == "stiffflop":
            k = DEFAULT_MODULES
        elif name.startswith("stiffflop_k") and name[len("stiffflop_k") :].isdigit():
            k = int(name[len("stiffflop_k") :])
        else:
            continue
        if (folder / "scene.xml").is_file() and model_folder_name(k) == name:
            counts.append(k)
    return sorted(counts)


MODEL_DIR = model_dir()
ROBOT_XML = MODEL_DIR / "stiffflop.xml"
SCENE_XML = MODEL_DIR / "scene.xml"
CALIBRATION_JSON = MODEL_DIR / "calibration.json"

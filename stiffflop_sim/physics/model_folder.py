"""A user's model folder, menagerie style: what ``stiffflop model --params F --out DIR`` writes
and what ``--model DIR`` reads.

The folder holds ``stiffflop.xml``, the scenes (``model.scenes.SCENES``: ``scene.xml``,
``tissue.xml``), ``calibration.json`` (the chamber map identified on this arm's physics),
``params.toml`` (every parameter, resolved: a robot file, ``robot_file``), a ``README.md``
that lists what differs from the default arm, and the ``LICENSE`` of the shipped model.
``MODEL_FILES`` names them.

``ModelFolder.open`` takes the folder or one of its scene files; ``chamber_map`` gives the
folder's map when it belongs to the loaded model (the fingerprint matches), so a controller on
the folder's arm uses the map that was identified for it, on any machine.
"""

from __future__ import annotations

import dataclasses
import pathlib
import shutil

import mujoco

from stiffflop_sim.atomic import atomic_write_text
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.model import generator, resources
from stiffflop_sim.model.scenes import SCENES
from stiffflop_sim.params import RobotParams
from stiffflop_sim.physics import calibration_files
from stiffflop_sim.physics import identify as identify_module
from stiffflop_sim.physics.calibration import ChamberMap
from stiffflop_sim.physics.layout import model_fingerprint
from stiffflop_sim.robot_file import differences, read_robot_file, write_robot_file

__all__ = ["MODEL_FILES", "ModelFolder", "scene_file", "write_model_folder"]

PARAMS_FILE = "params.toml"
MODEL_FILES = (
    "stiffflop.xml",
    *(scene.file for scene in SCENES.values()),
    "calibration.json",
    PARAMS_FILE,
    "README.md",
    "LICENSE",
)


@dataclasses.dataclass(frozen=True)
class ModelFolder:
    """A model folder on disk: ``path``, and its resolved ``params`` (None where the folder
    has no ``params.toml``, as a hand-made one may not)."""

    path: pathlib.Path
    params: RobotParams | None

    @classmethod
    def open(cls, where: str | pathlib.Path) -> ModelFolder:
        """The folder ``where`` names: the folder itself or a scene file in it."""
        where = pathlib.Path(where)
        folder = where if where.is_dir() else where.parent
        if where.is_dir() and not (folder / SCENES["default"].file).is_file():
            raise UserInputError(
                f"--model {where}: a folder without {SCENES['default'].file}; give a model "
                "folder ('stiffflop model --params F --out DIR' writes one) or a scene file"
            )
        params_file = folder / PARAMS_FILE
        params = read_robot_file(params_file) if params_file.is_file() else None
        return cls(folder, params)

    @classmethod
    def of_scene(cls, scene_file: str | pathlib.Path) -> ModelFolder | None:
        """The user's model folder that ``scene_file`` lies in, or None: a folder counts as
        one where it holds ``params.toml`` (the shipped ``models/`` folders do not)."""
        folder = pathlib.Path(scene_file).parent
        return cls.open(folder) if (folder / PARAMS_FILE).is_file() else None

    def scene(self, name: str = "default") -> pathlib.Path:
        """The file of scene ``name`` (``SCENES``) in this folder."""
        if name not in SCENES:
            raise UserInputError(f"unknown scene {name!r}; allowed: {', '.join(map(repr, SCENES))}")
        path = self.path / SCENES[name].file
        if not path.is_file():
            raise UserInputError(f"model folder {self.path} has no {SCENES[name].file}")
        return path

    def chamber_map(self, model: mujoco.MjModel) -> ChamberMap | None:
        """The folder's ``calibration.json`` if it was identified on ``model``, else None (the
        controller then finds or identifies one: ``calibration_files.load_or_identify``)."""
        path = self.path / "calibration.json"
        if not path.is_file():
            return None
        stored = calibration_files.read_calibration(path)
        return stored if stored.fingerprint == model_fingerprint(model) else None


def scene_file(where: str | pathlib.Path, scene: str = "default") -> pathlib.Path:
    """The scene file that ``--model where`` names: ``where`` itself, or, for a model folder,
    its ``scene`` (``SCENES``); a path that is neither is one line."""
    path = pathlib.Path(where)
    if path.is_dir():
        return ModelFolder.open(path).scene(scene)
    if not path.is_file():
        raise UserInputError(f"--model {where}: no such scene file or model folder")
    return path


def _readme(params: RobotParams, source: str) -> str:
    """README.md of a model folder: what it is, what differs from the default arm, and how to
    use and regenerate it."""
    rows = [
        f"| `{key}` | {value} | {default['value']} | {default['unit']} |"
        for key, (value, default) in differences(params).items()
    ]
    changed = (
        ["| key | this arm | default arm | unit |", "| --- | --- | --- | --- |", *rows]
        if rows
        else ["None: this is the default arm."]
    )
    files = "\n".join(f"- `{name}`" for name in MODEL_FILES)
    return "\n".join(
        [
            "# A STIFF-FLOP arm for MuJoCo",
            "",
            f"Generated by `stiffflop model --params {source} --out DIR` from the robot file",
            f"`{source}`; `{PARAMS_FILE}` holds every parameter as resolved (the keys of",
            "`stiffflop model --describe`, each value in SI units).",
            "",
            "Files:",
            "",
            files,
            "",
            "Parameters that differ from the default arm:",
            "",
            *changed,
            "",
            "Use it with `--model DIR` of `stiffflop simulate`, `render`, `tip-errors`, `bench`",
            "and `calibrate` (`stiffflop simulate --demo circle --model DIR --out runs/mine`),",
            "or load `scene.xml` with plain MuJoCo. `calibration.json` is the chamber map",
            "identified on this arm's physics; the controller uses it, and the workspace limits",
            f"of `{PARAMS_FILE}`, while it matches the model. Regenerate the folder with the same",
            f"command; `stiffflop model --describe --params DIR/{PARAMS_FILE}` prints every value",
            "with its source.",
            "",
        ]
    )


def write_model_folder(params: RobotParams, folder: pathlib.Path, *, source: str) -> list[str]:
    """Write the model folder of ``params`` into ``folder`` (``MODEL_FILES``) and return the
    names written; ``source`` is the robot file it came from (for its README).

    The chamber map is identified on the new model's physics (``identify.identify``, tens of
    seconds), unless the folder already holds this model's map, which is kept.
    """
    folder = pathlib.Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    generator.write_model_files(params, folder)
    model = generator.load_model(folder / SCENES["default"].file)
    calibration = folder / "calibration.json"
    try:
        kept = ModelFolder(folder, params).chamber_map(model)
    except UserInputError:  # an unreadable calibration.json (--force): identified again
        kept = None
    if kept is None:
        calibration_files.write_calibration(identify_module.identify(model), calibration)
    write_robot_file(params, folder / PARAMS_FILE, header=f"resolved from {source}")
    atomic_write_text(folder / "README.md", _readme(params, source))
    shutil.copyfile(resources.MODEL_DIR / "LICENSE", folder / "LICENSE")
    return list(MODEL_FILES)

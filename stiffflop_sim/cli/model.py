"""``stiffflop model``: regenerate a model folder (``models/stiffflop``, or
``models/stiffflop_kK``) from ``RobotParams``, identifying its chamber map when
``calibration.json`` does not match; ``--check`` and ``--describe`` change nothing."""

from __future__ import annotations

import argparse
import json
import pathlib

from stiffflop_sim.cli.calibrate import check_source_checkout
from stiffflop_sim.cli.options import positive
from stiffflop_sim.errors import UserInputError

__all__ = ["add_arguments", "main"]


def add_arguments(mdl: argparse.ArgumentParser) -> None:
    """The options of ``stiffflop model``."""
    mdl.add_argument(
        "--modules",
        type=positive(int),
        default=2,
        help="number of modules K: 2 is models/stiffflop, any other K models/stiffflop_kK",
    )
    what = mdl.add_mutually_exclusive_group()
    what.add_argument("--check", action="store_true", help="only check that the files are current")
    what.add_argument(
        "--describe",
        action="store_true",
        help="print the model's physical parameters as JSON, each with its unit and source",
    )


def _calibration_current(folder: pathlib.Path, model) -> bool:
    from stiffflop_sim.physics import calibration_files
    from stiffflop_sim.physics.layout import model_fingerprint

    path = folder / "calibration.json"
    if not path.is_file():
        return False
    stored = calibration_files._read(path, missing_ok=False)
    return stored is not None and stored.fingerprint == model_fingerprint(model)


def main(args: argparse.Namespace) -> int:
    from stiffflop_sim.model import generator as model_mod
    from stiffflop_sim.model import resources
    from stiffflop_sim.physics import calibration_files
    from stiffflop_sim.physics import identify as identify_module

    n_modules = getattr(args, "modules", resources.DEFAULT_MODULES)
    params = model_mod.arm_params(n_modules)
    folder = resources.model_dir(n_modules)
    if args.describe:
        from stiffflop_sim.params import describe
        from stiffflop_sim.probes.workspace import pressure_workspace

        described = describe(params)
        scene = model_mod.load_model(resources.scene_xml(n_modules))
        described["workspace"] = pressure_workspace(scene)
        print(json.dumps(described, indent=2))
        return 0
    files = model_mod.model_files(params)
    name = f"models/{folder.name}"
    if args.check:
        stale = [
            file
            for file, text in files.items()
            if not (folder / file).is_file() or (folder / file).read_text() != text
        ]
        if not stale and not _calibration_current(
            folder, model_mod.load_model(folder / "scene.xml")
        ):
            stale = ["calibration.json"]
        if stale:
            raise UserInputError(
                f"{name}: {', '.join(stale)} out of date; run 'stiffflop model --modules "
                f"{n_modules}'"
            )
        print(f"{name} is current")
        return 0
    check_source_checkout(folder)
    model_mod.write_model_files(params, folder)
    print(f"wrote {', '.join(files)} in {folder}")
    model = model_mod.load_model(folder / "scene.xml")
    if _calibration_current(folder, model):
        print(f"{folder / 'calibration.json'} belongs to this model: kept")
        return 0
    calibration_files.write_calibration(
        identify_module.identify(model), folder / "calibration.json"
    )
    print(f"wrote {folder / 'calibration.json'} (chamber map identified on the new model)")
    return 0

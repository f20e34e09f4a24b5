"""``stiffflop calibrate``: identify a model's chamber map (``physics.identify``), and with
``--write`` store it beside a shipped scene."""

from __future__ import annotations

import argparse
import json
import pathlib

from stiffflop_sim.cli.options import add_model, load_scene
from stiffflop_sim.errors import UserInputError

__all__ = ["add_arguments", "check_source_checkout", "main"]


def add_arguments(cal: argparse.ArgumentParser) -> None:
    """The options of ``stiffflop calibrate``."""
    add_model(cal)
    cal.add_argument(
        "--write",
        action="store_true",
        help="write the calibration.json beside a shipped scene (models/stiffflop*/) or in "
        "a model folder",
    )


def main(args: argparse.Namespace) -> int:
    from stiffflop_sim.physics import calibration_files
    from stiffflop_sim.physics import identify as identify_module

    model, path = load_scene(args.model)
    cmap = identify_module.identify(model)
    print(
        json.dumps(
            {
                k: v
                for k, v in cmap.to_json().items()
                if k
                in (
                    "fingerprint",
                    "rest_length",
                    "axial_stiffness",
                    "bend_stiffness",
                    "bend_stiffness3",
                    "fit_rms",
                )
            },
            indent=2,
        )
    )
    if args.write:
        from stiffflop_sim.model import resources

        shipped = {
            resources.scene_xml(k).resolve(): resources.calibration_json(k)
            for k in resources.shipped_module_counts()
        }
        from stiffflop_sim.physics.model_folder import ModelFolder

        target = shipped.get(pathlib.Path(path).resolve())
        folder = ModelFolder.of_scene(path)
        if target is not None:
            check_source_checkout(target.parent)
        elif folder is not None:  # a user's model folder
            target = folder.path / "calibration.json"
        else:
            raise UserInputError(
                f"--write only applies to a shipped models/stiffflop*/scene.xml or a model "
                f"folder's scene (stiffflop model --params F --out DIR), not {path}"
            )
        if calibration_files.write_calibration(cmap, target):
            print(f"wrote {target}")
        else:
            print(f"{target} already holds this map (to the identification's round-off): kept")
    return 0


def check_source_checkout(folder: pathlib.Path) -> None:
    """Regenerating the model writes the source folder: never into an installed package."""
    if "site-packages" in folder.parts or "dist-packages" in folder.parts:
        raise UserInputError(
            f"the model folder {folder} belongs to an installed package; regenerate the model "
            "in a source checkout (pip install -e .)"
        )

"""What the ``stiffflop`` commands share: option builders (``--out``/``--force``, the video
options), the help formatter, and loading the scene a command runs on."""

from __future__ import annotations

import argparse

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_UNSTABLE",
    "Formatter",
    "add_model",
    "add_out",
    "add_video_options",
    "check_video",
    "load_scene",
    "positive",
    "video_defaults",
]

EXIT_BAD_INPUT = 2  # a UserInputError: bad file, shape, value or option
EXIT_UNSTABLE = 3  # a SimulationUnstableError (its partial record is still written)


def video_defaults() -> dict:
    """The video options' attribute names and defaults (``video.options.DEFAULT_VIDEO``); in
    ``simulate`` they apply with --video only.  Read when a parser is built, so that the
    commands without video (and ``stiffflop --help``) do not import the video stage."""
    from stiffflop_sim.video.options import DEFAULT_VIDEO

    return {
        "fps": DEFAULT_VIDEO.fps,
        "width": DEFAULT_VIDEO.width,
        "height": DEFAULT_VIDEO.height,
        "camera": DEFAULT_VIDEO.camera,
        "no_overlay": not DEFAULT_VIDEO.overlay,
    }


def positive(kind):
    """An argparse type: ``kind`` (int or float) of the text, refused unless > 0."""

    def parse(text: str):
        value = kind(text)
        if not value > 0:
            raise argparse.ArgumentTypeError(f"{text} must be > 0")
        return value

    return parse


class Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """--help shows every option's default once: not for flags (a ``store_true`` or
    ``store_false`` option's default is only the absence of the flag), not 'default: None',
    and not where the help text already says its default."""

    def _get_help_string(self, action):
        text = action.help or ""
        if (
            action.default is None
            or isinstance(action.default, bool)
            or action.nargs == 0
            or "default" in text
        ):
            return text
        return super()._get_help_string(action)


def add_video_options(parser: argparse.ArgumentParser) -> None:
    """--fps, --width, --height, --camera, --no-overlay, with ``video_defaults()``."""
    video = video_defaults()
    parser.add_argument(
        "--fps", type=positive(float), default=video["fps"], help="video frame rate (1/s)"
    )
    parser.add_argument(
        "--width", type=positive(int), default=video["width"], help="video width (px, even)"
    )
    parser.add_argument(
        "--height", type=positive(int), default=video["height"], help="video height (px, even)"
    )
    parser.add_argument(
        "--camera",
        default=video["camera"],
        help="camera of the scene (front, side, perspective, below) or free (an overview) "
        "(default: %(default)s)",
    )
    parser.add_argument(
        "--no-overlay", action="store_true", help="no time, labels or tip ring on the frames"
    )


def add_model(parser, default: str = "the shipped arm") -> None:
    """--model: the arm, a scene file or a model folder (``stiffflop model --params F --out
    DIR``); ``default`` says what is used without it.  ``parser`` may be a mutually exclusive
    group."""
    parser.add_argument(
        "--model",
        default=None,
        help=f"your arm: a scene file, or a model folder ('stiffflop model --params F --out "
        f"DIR') (default: {default})",
    )


def add_out(parser: argparse.ArgumentParser, what: str, *, required: bool = True) -> None:
    """--out (the folder, ``what`` it receives) and --force (overwrite this command's files)."""
    parser.add_argument(
        "--out", required=required, default=None, help=f"output folder ({what}); created if missing"
    )
    parser.add_argument(
        "--force", action="store_true", help="overwrite this command's files in --out"
    )


def check_video(model, args) -> None:
    """The video options, against the scene: its cameras and its offscreen buffer."""
    from stiffflop_sim.video.framing import check_camera
    from stiffflop_sim.video.render import check_size

    check_camera(model, args.camera)
    check_size(model, args.width, args.height)


def load_scene(path, scene: str = "default"):
    """(model, path) of ``--model path``: a scene file, or a model folder (its ``scene``:
    ``physics.model_folder``); the shipped ``scene`` when None."""
    from stiffflop_sim.model import generator as model_mod
    from stiffflop_sim.physics.model_folder import scene_file

    path = model_mod.scene_path(scene) if path is None else scene_file(path, scene)
    return model_mod.load_model(path), path

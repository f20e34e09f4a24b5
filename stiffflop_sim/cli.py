"""``stiffflop`` command line: simulate, render, bench, calibrate, tip-errors, model, and the
learning commands reproduce, primitives, new-goals, variability.

Two errors end with one line on stderr and a non-zero exit: ``UserInputError`` (bad file,
shape, value or option, an infeasible target in ``--strict``), exit 2, and
``SimulationUnstableError``, exit 3 (its partial record is still written).  Anything else is
an internal error and keeps its traceback.  This module is the one place where the simulator
and the learning package meet: the learning commands dispatch to ``stiffflop_learning.experiment``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from stiffflop_sim import __version__
from stiffflop_sim.choices import DEMOS, FEASIBILITY_MODES, INITIAL_STATES
from stiffflop_sim.commands import DEFAULT_MAX_TIP_SHIFT_MM, EXIT_UNSTABLE, HANDLERS
from stiffflop_sim.errors import SimulationUnstableError, UserInputError
from stiffflop_sim.model.scenes import SCENES
from stiffflop_sim.video.options import DEFAULT_VIDEO

__all__ = ["main"]

EXIT_BAD_INPUT = 2


def _positive(kind):
    def parse(text: str):
        value = kind(text)
        if not value > 0:
            raise argparse.ArgumentTypeError(f"{text} must be > 0")
        return value

    return parse


# the video options and their defaults; in ``simulate`` they apply with --video only
VIDEO_DEFAULTS = {
    "fps": DEFAULT_VIDEO.fps,
    "width": DEFAULT_VIDEO.width,
    "height": DEFAULT_VIDEO.height,
    "camera": DEFAULT_VIDEO.camera,
    "no_overlay": not DEFAULT_VIDEO.overlay,
}


def _add_video_options(parser: argparse.ArgumentParser) -> None:
    video = VIDEO_DEFAULTS
    parser.add_argument(
        "--fps", type=_positive(float), default=video["fps"], help="video frame rate (1/s)"
    )
    parser.add_argument(
        "--width", type=_positive(int), default=video["width"], help="video width (px, even)"
    )
    parser.add_argument(
        "--height", type=_positive(int), default=video["height"], help="video height (px, even)"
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


def _add_out(parser: argparse.ArgumentParser, what: str, *, required: bool = True) -> None:
    parser.add_argument(
        "--out", required=required, default=None, help=f"output folder ({what}); created if missing"
    )
    parser.add_argument(
        "--force", action="store_true", help="overwrite this command's files in --out"
    )


def _subparser(sub, name: str, help_text: str) -> argparse.ArgumentParser:
    return sub.add_parser(name, help=help_text, description=help_text, formatter_class=_Formatter)


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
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


def _build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; of the learning commands, only ``command``'s options are built."""
    parser = argparse.ArgumentParser(
        prog="stiffflop",
        description="STIFF-FLOP soft robot in MuJoCo: simulation, video, benchmarks, learning.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    sim = _subparser(sub, "simulate", "run a CC trajectory (t, cc) on the physics")
    src = sim.add_mutually_exclusive_group(required=True)
    src.add_argument("trajectory", nargs="?", help="TRAJ.npz with t (T,) s and cc (T, K, 3)")
    src.add_argument(
        "--demo",
        choices=DEMOS,
        help="built-in trajectory (press: into the tissue; it runs in the tissue scene)",
    )
    _add_out(sim, "run.npz, summary.json, video.mp4 with --video")
    sim.add_argument(
        "--duration",
        type=float,
        help="seconds to simulate (default: the file's 'duration', else the span of t)",
    )
    sim.add_argument(
        "--settle",
        type=float,
        default=None,
        help="seconds held at the first target before recording starts (default: the file's"
        " 'settle', else 0)",
    )
    sim.add_argument(
        "--initial",
        choices=INITIAL_STATES,
        default=None,
        help="where the arm starts: home (straight, at rest) or static (at rest at the first"
        " target, solved statically) (default: the file's 'initial', else home)",
    )
    sim.add_argument(
        "--max-tip-shift",
        type=float,
        default=DEFAULT_MAX_TIP_SHIFT_MM,
        help="refuse a trajectory whose infeasible targets would move the tip by more than this"
        " (mm, >= 0; inf allows any)",
    )
    sim.add_argument(
        "--strict",
        action="store_true",
        help="infeasible targets are an error instead of being clipped",
    )
    sim.add_argument(
        "--feasibility",
        choices=FEASIBILITY_MODES,
        default=None,
        help="how an infeasible target is moved: 'tip' keeps the tip nearest the requested one"
        " (all modules jointly), 'module' moves each offending module alone (default: the"
        " file's 'feasibility', else tip)",
    )
    scene = sim.add_mutually_exclusive_group()
    scene.add_argument(
        "--scene",
        default=None,  # an unknown name: model.scene_path's one line
        help="shipped scene: "
        + "; ".join(f"{name}: {s.summary}" for name, s in SCENES.items())
        + " (default: tissue for --demo press, else default)",
    )
    scene.add_argument("--model", default=None, help="a scene file instead of --scene")
    sim.add_argument("--video", action="store_true", help="also render video.mp4 into --out")
    _add_video_options(sim)

    ren = _subparser(sub, "render", "render a run folder to video.mp4 through EGL")
    ren.add_argument("run_dir", help="a run folder (run.npz, summary.json) of 'simulate'")
    _add_out(ren, "video.mp4; default: the run folder", required=False)
    ren.add_argument(
        "--model",
        default=None,
        help="the scene file of the run (default: the one its summary.json names, or the "
        "shipped scene with the same bytes)",
    )
    ren.add_argument("--no-trail", action="store_true", help="do not draw the tip trail")
    _add_video_options(ren)

    bench = _subparser(sub, "bench", "controlled-loop throughput vs bare mj_step")
    bench.add_argument(
        "--seconds", type=_positive(float), default=3.0, help="simulated seconds per timing"
    )
    bench.add_argument(
        "--repeats", type=_positive(int), default=3, help="timings per case (the best counts)"
    )
    _add_out(bench, "bench.json; without it, printed only", required=False)

    tip = _subparser(sub, "tip-errors", "static and dynamic tip-error figures")
    tip.add_argument(
        "--targets", type=_positive(int), default=100, help="random feasible static targets"
    )
    tip.add_argument("--seed", type=int, default=0, help="seed of the random targets")
    tip.add_argument(
        "--hold", type=_positive(float), default=2.0, help="seconds each static target is held"
    )
    _add_out(tip, "tip_errors.json and its figures; without it, printed only", required=False)

    cal = _subparser(sub, "calibrate", "identify the chamber map of a model")
    cal.add_argument("--model", default=None, help="scene file (default: the shipped scene)")
    cal.add_argument(
        "--write",
        action="store_true",
        help="write the calibration.json beside a shipped scene (models/stiffflop*/ only)",
    )

    mdl = _subparser(
        sub,
        "model",
        "regenerate models/stiffflop/*.xml (or models/stiffflop_kK/ for --modules K) from "
        "RobotParams, and identify its chamber map when calibration.json does not match",
    )
    mdl.add_argument(
        "--modules",
        type=_positive(int),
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

    for name, (module, help_text) in LEARNING_COMMANDS.items():
        learning_parser = _subparser(sub, name, help_text)
        if name == command:
            importlib.import_module(module).add_arguments(learning_parser)
    return parser


# The commands of ``stiffflop_learning.experiment``: name -> (module with add_arguments and main,
# help). A module is imported only when its command is the one asked for (it costs ~1.6 s of imports
# to build them all, which every other command would pay).
LEARNING_COMMANDS = {
    "reproduce": (
        "stiffflop_learning.experiment.cli",
        "the paper's experiment: imitation + RWR on physics",
    ),
    "primitives": (
        "stiffflop_learning.experiment.primitives",
        "the paper's motion primitives (Fig. 7) on the physics: bend, elongation, combination",
    ),
    "new-goals": (
        "stiffflop_learning.experiment.new_goals",
        "condition a finished reproduce run's eq. 5 model on new goals, and measure them",
    ),
    "variability": (
        "stiffflop_learning.experiment.variability",
        "a jamming schedule from the demonstration's GMR covariance vs soft and stiff, "
        "under a tip load",
    ),
}


def _command_of(argv: list[str]) -> str | None:
    """The subcommand ``argv`` asks for: its first argument that is not an option."""
    return next((arg for arg in argv if not arg.startswith("-")), None)


def _check_unused_options(args: argparse.Namespace) -> None:
    """Refuse options that would be silently ignored: ``simulate``'s video options without
    ``--video``.  (Options that exclude each other are argparse's mutually exclusive groups.)"""
    if args.command == "simulate" and not args.video:
        given = [
            "--" + name.replace("_", "-")
            for name, default in VIDEO_DEFAULTS.items()
            if getattr(args, name) != default
        ]
        if given:
            raise UserInputError(
                f"{', '.join(given)} set{'s' if len(given) == 1 else ''} the video, which "
                "simulate writes only with --video: add --video or leave "
                f"{'it' if len(given) == 1 else 'them'} out"
            )


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = _build_parser(_command_of(argv))
    args = parser.parse_args(argv)
    if args.command in LEARNING_COMMANDS:
        handler = importlib.import_module(LEARNING_COMMANDS[args.command][0]).main
    else:
        handler = HANDLERS[args.command]
    try:
        _check_unused_options(args)
        code = int(handler(args) or 0)
    except UserInputError as exc:
        print(f"stiffflop: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SimulationUnstableError as exc:
        print(f"stiffflop: error: {exc}", file=sys.stderr)
        return EXIT_UNSTABLE
    except KeyboardInterrupt:
        print("stiffflop: interrupted", file=sys.stderr)
        code = 130
    if code in (130, 143):  # SIGINT or SIGTERM: cleaned up, the process is about to exit;
        import gc  # its last garbage collections, over every object, took 0.2-0.4 s of the

        gc.freeze()  # one second the exit may take (frozen, they skip them; the OS frees all)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

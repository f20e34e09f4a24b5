"""``stiffflop``: the command line of the simulator and of the learning package, one table.

``COMMANDS`` maps each command's name to the module that implements it and its one-line
help; every such module offers the same protocol, ``add_arguments(parser)`` and
``main(args) -> int``.  Only the module of the command asked for is imported (the learning
commands' imports alone cost ~1.6 s, which every other command would pay).  A new command is
one module and one line here.  A newcomer opens ``simulate`` first (and ``options``, what the
commands share).

Two errors end with one line on stderr and a non-zero exit: ``UserInputError`` (bad file,
shape, value or option, an infeasible target in ``--strict``), exit 2, and
``SimulationUnstableError``, exit 3 (its partial record is still written).  Anything else is
an internal error and keeps its traceback.  This package is the one place where the simulator
and the learning package meet.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from stiffflop_sim import __version__
from stiffflop_sim.cli.options import EXIT_BAD_INPUT, EXIT_UNSTABLE, Formatter
from stiffflop_sim.errors import SimulationUnstableError, UserInputError

__all__ = ["COMMANDS", "main"]

# name -> (the module with add_arguments and main, the command's one-line help)
COMMANDS = {
    "simulate": ("stiffflop_sim.cli.simulate", "run a CC trajectory (t, cc) on the physics"),
    "render": ("stiffflop_sim.cli.render", "render a run folder to video.mp4 through EGL"),
    "view": (
        "stiffflop_sim.cli.view",
        "a run folder as index.html: the arm in 3-D with a time slider and plots, in a browser "
        "from disk (no server)",
    ),
    "bench": ("stiffflop_sim.cli.bench", "controlled-loop throughput vs bare mj_step"),
    "tip-errors": ("stiffflop_sim.cli.tip_errors", "static and dynamic tip-error figures"),
    "calibrate": ("stiffflop_sim.cli.calibrate", "identify the chamber map of a model"),
    "identify": (
        "stiffflop_sim.cli.identify",
        "fit your arm's modulus, damping, pneumatic lag and delay (and k_max) to measured tip "
        "paths: --data DIR of CSV -> --out DIR with identified.toml for model --params",
    ),
    "model": (
        "stiffflop_sim.cli.model",
        "regenerate models/stiffflop/*.xml (or models/stiffflop_kK/ for --modules K) from "
        "RobotParams, and identify its chamber map when calibration.json does not match",
    ),
    "reproduce": (
        "stiffflop_learning.experiment.cli",
        "the paper's experiment: imitation + RWR on physics",
    ),
    "primitives": (
        "stiffflop_learning.experiment.studies.primitives",
        "the paper's motion primitives (Fig. 7) on the physics: bend, elongation, combination",
    ),
    "new-goals": (
        "stiffflop_learning.experiment.studies.new_goals",
        "condition a finished reproduce run's eq. 5 model on new goals, and measure them",
    ),
    "contextual-goals": (
        "stiffflop_learning.experiment.studies.contextual_goals",
        "train a contextual policy on goals drawn within a radius of the demonstration's, and "
        "measure it on held-out goals at 0 rollouts against a fresh search per goal",
    ),
    "variability": (
        "stiffflop_learning.experiment.studies.variability",
        "a jamming schedule from the demonstration's GMR covariance vs soft and stiff, "
        "under a tip load",
    ),
    "variability-demos": (
        "stiffflop_learning.experiment.studies.variability_demos",
        "jamming schedules from the spread of several demonstrations of the reach vs soft, "
        "stiff and a hand-made one, under a tip load",
    ),
}


def _build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; of the commands, only ``command``'s module is imported and its options built."""
    parser = argparse.ArgumentParser(
        prog="stiffflop",
        description="STIFF-FLOP soft robot in MuJoCo: simulation, video, benchmarks, learning.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module, help_text) in COMMANDS.items():
        sub_parser = sub.add_parser(
            name, help=help_text, description=help_text, formatter_class=Formatter
        )
        if name == command:
            importlib.import_module(module).add_arguments(sub_parser)
    return parser


def _command_of(argv: list[str]) -> str | None:
    """The subcommand ``argv`` asks for: its first argument that is not an option."""
    return next((arg for arg in argv if not arg.startswith("-")), None)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = _build_parser(_command_of(argv))
    args = parser.parse_args(argv)
    handler = importlib.import_module(COMMANDS[args.command][0]).main
    try:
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
    except BrokenPipeError:  # the reader of stdout left (``stiffflop model --describe | head``)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so that the exit's flush does not raise again
        return 141  # 128 + SIGPIPE, as a process killed by the closed pipe reports it
    if code in (130, 143):  # SIGINT or SIGTERM: cleaned up, the process is about to exit;
        import gc  # its last garbage collections, over every object, took 0.2-0.4 s of the

        gc.freeze()  # one second the exit may take (frozen, they skip them; the OS frees all)
    return code

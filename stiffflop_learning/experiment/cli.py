"""Options of ``stiffflop reproduce`` and its entry point (``stiffflop_sim.cli`` dispatches)."""

from __future__ import annotations

import argparse
import pathlib
import sys
from argparse import SUPPRESS

from stiffflop_learning.experiment.config import (
    EVALUATORS,
    INITIAL_SHAPES,
    METHODS,
    ExperimentConfig,
    read_config,
)
from stiffflop_learning.experiment.runner import BACKENDS, RAY_TASKS
from stiffflop_sim.choices import FEASIBILITY_MODES
from stiffflop_sim.video.options import DEFAULT_VIDEO

__all__ = ["add_arguments", "main"]

_DEFAULT = ExperimentConfig()
EXIT_INTERRUPTED = {2: 130, 15: 143}  # 128 + signal number, as a shell reports it


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Options of ``stiffflop reproduce``."""
    parser.add_argument(
        "--out", type=pathlib.Path, required=True, help="output folder (new or empty)"
    )
    parser.add_argument(
        "--runs", type=int, default=SUPPRESS, help="independent seeded runs (default: 1)"
    )
    parser.add_argument(
        "--iterations",
        type=int,
        default=SUPPRESS,
        help=f"self-refinement iterations after the {_DEFAULT.n_initial} initial rollouts "
        f"(default: {_DEFAULT.iterations})",
    )
    parser.add_argument("--seed", type=int, default=SUPPRESS, help="master seed (default: 0)")
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="processes, or the CPUs of a local Ray (default: all cores; with --address the "
        "cluster's CPUs)",
    )
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default="process",
        help="where rollouts run: worker processes, or Ray tasks (needs the ray extra; "
        "default: %(default)s)",
    )
    parser.add_argument(
        "--address",
        default=None,
        help="with --backend ray: the cluster's head node HOST:PORT, ray://HOST:PORT or auto "
        "(default: start a local Ray)",
    )
    parser.add_argument(
        "--ray-tasks",
        choices=RAY_TASKS,
        default="rollouts",
        help="with --backend ray: one Ray task per rollout, or per whole run (its search inside "
        "the task; an interrupted run restarts from its last checkpoint; default: %(default)s)",
    )
    parser.add_argument("--method", choices=METHODS, default=SUPPRESS, help="search (default: rwr)")
    parser.add_argument(
        "--evaluator",
        choices=EVALUATORS,
        default=SUPPRESS,
        help="rollouts (default: physics)",
    )
    parser.add_argument(
        "--initial-shape",
        choices=INITIAL_SHAPES,
        default=SUPPRESS,
        help="the initial random policies' spread: along the directions that move the goal on "
        "CC kinematics, or isotropic, the paper's draw (default: goal; docs/figure13.md)",
    )
    parser.add_argument(
        "--feasibility",
        choices=FEASIBILITY_MODES,
        default=SUPPRESS,
        help="how the controller moves infeasible targets (default: tip)",
    )
    parser.add_argument(
        "--demo",
        default=SUPPRESS,
        help="the demonstration: a built-in motion (octopus) or a .npz/.csv arm recording "
        "(stiffflop_learning.octopus.load_recording: 'points' (T, N, 3) in m, or "
        "frame,index,x,y,z rows)",
    )
    parser.add_argument(
        "--modules",
        type=int,
        default=SUPPRESS,
        help="modules of the arm; K other than 2 uses models/stiffflop_kK "
        "('stiffflop model --modules K' makes it)",
    )
    parser.add_argument(
        "--model",
        default=SUPPRESS,
        help="your arm: a model folder ('stiffflop model --params F --out DIR') or a scene "
        "file; its module count is read from it (default: the shipped arm)",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the experiment in --out with the settings of its config.json (an option "
        "given again must agree with them, except --iterations, which may grow it)",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="start afresh in --out, deleting an earlier experiment's checkpoints and outputs",
    )
    parser.add_argument("--no-video", dest="video", action="store_false", help="skip reach.mp4")
    parser.add_argument("--quiet", dest="progress", action="store_false", help="no progress bars")
    return parser


# the options that are settings of the experiment (config.json): option dest -> field
CONFIG_OPTIONS = {
    "demo": "demo",
    "modules": "n_modules",
    "runs": "runs",
    "iterations": "iterations",
    "seed": "seed",
    "method": "method",
    "evaluator": "evaluator",
    "feasibility": "feasibility",
    "initial_shape": "initial_shape",
}


def config_from_args(args: argparse.Namespace) -> ExperimentConfig:
    """The experiment's settings: the options given, over the defaults, or with ``--resume``
    over the folder's config.json (``runner.reproduce`` then refuses a given option that
    conflicts with it).  ``--resume`` on a folder that holds no experiment yet starts one
    (``scripts/main.sh`` always passes it, so that a rerun continues)."""
    given = {field: getattr(args, dest) for dest, field in CONFIG_OPTIONS.items() if dest in args}
    if "model" in args:  # the arm's scene file and module count, read from it
        from stiffflop_learning.experiment.task import model_settings

        given.update(model_settings(args.model, given.get("n_modules")))
    stored = read_config(args.out) if args.resume and args.out.is_dir() else None
    if stored is None:
        return ExperimentConfig(**given)
    changed = {k: v for k, v in given.items() if v != getattr(stored, k)}
    return stored.replace(**changed) if changed else stored


def main(args: argparse.Namespace) -> int:
    """Run the experiment from parsed arguments; prints the summary, returns the exit code.

    Bad options raise ``UserInputError`` (one line on stderr, from ``stiffflop_sim.cli``);
    Ctrl-C or SIGTERM prints how to continue and returns 130 or 143.
    """
    from stiffflop_learning.experiment.outputs.report import summary_text
    from stiffflop_learning.experiment.rollouts.pool import WorkersKeepDying
    from stiffflop_learning.experiment.runner import (
        ExperimentInterrupted,
        ReproduceOptions,
        reproduce,
    )

    config = config_from_args(args)
    options = ReproduceOptions(
        workers=args.workers,
        resume=args.resume,
        force=args.force,
        video=DEFAULT_VIDEO if args.video else None,
        progress=args.progress,
        backend=args.backend,
        address=args.address,
        ray_tasks=args.ray_tasks,
    )
    try:
        report = reproduce(config, args.out, options)
    except ExperimentInterrupted as interrupted:
        print(f"stiffflop: {interrupted}", file=sys.stderr)
        return EXIT_INTERRUPTED.get(interrupted.signum, 1)
    except WorkersKeepDying as dying:  # the machine's doing, not a bug: say how to go on
        print(f"stiffflop: error: {dying}", file=sys.stderr)
        return 1
    if report.get("finished_before"):
        print(
            f"stiffflop: {args.out} already holds this experiment, finished: nothing was run or "
            "rewritten (--force starts it afresh)",
            file=sys.stderr,
        )
    print(summary_text(report))
    return 0

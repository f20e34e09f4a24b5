"""``stiffflop primitives``: the paper's Figure 7 motion primitives played on the physics.

Malekzadeh, Calinon et al. 2014, "Emulation of octopus motion primitives": a bend propagation and an
elongation of the proximal arm, set by hand as DS-GMR models (``stiffflop_learning.primitives``),
and their weighted combination.  Each is reproduced by eq. (4), retargeted to the robot's K modules
(``retarget.to_modules``: the paper's retargeting and hard limits) and played by the controller on
the MuJoCo physics (``stiffflop_sim.run.run``), from rest at its first target and with the main
experiment's settle, tail and feasibility projection.  As ``stiffflop simulate``, a primitive whose
pressure-infeasible targets would move the tip by more than ``trajectory.DEFAULT_MAX_TIP_SHIFT`` (5
mm; large ``--weights``) is refused with one line, before anything is written.

The primitives' arm (choices, each for a reason)
------------------------------------------------
- ``MODULE_LENGTH`` = 66 mm per module at rest: inside the pressure-feasible length band of a
  straight module (52-88 mm) and of one bent by the bend's ``BEND_TURN`` = 0.9 rad in every
  direction (64-76 mm; ``stiffflop model --describe``, ``Limits.length_range``), and leaving
  the elongation's 66 + 15 = 81 mm inside the straight band.
- ``BEND_WIDTH`` = 40 mm (FWHM) is shorter than a module, so the bend lies mostly in one module
  at a time and its passage from module 1 to module 2 shows in the CC variables.
- ``BEND_SPEED`` = arm length / duration: the bend runs from the base to the tip in one
  movement (``duration``, default the experiment's 2 s: an octopus reach lasts 1-2 s).
- ``EXTENSION`` = 15 mm over the proximal module (``proximal_length`` = one module): +23 %,
  within the straight band's 88 mm.
- ``DEFAULT_WEIGHTS`` = (0.7, 0.3) (bend, elongation): a reach mostly by bend propagation.

Outputs in ``--out``: report.json (per primitive, ``primitive_report``: design, tip path,
CC-vs-physics tip and module errors, measured bend speed), primitives.png
(``primitive_figures``), primitives.mp4 (the three runs back to back; unless ``--no-video``)
and bend_run/, elongation_run/,
combination_run/ (each run's record, re-renderable with ``stiffflop render``).
"""

from __future__ import annotations

import argparse
import math
import pathlib

import numpy as np

from stiffflop_learning import pipeline, retarget
from stiffflop_learning import primitives as prim
from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.rollouts.evaluators import experiment_arm, experiment_run
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.video.options import VideoOptions

__all__ = ["add_arguments", "build_primitives", "main", "parse_weights", "play", "run"]

REPORT_FORMAT, REPORT_VERSION = "stiffflop-primitives-report", 1
MODULE_LENGTH = 0.066  # m, see the module docstring
BEND_TURN = 0.9  # rad, total turn of the travelling bend
BEND_WIDTH = 0.040  # m, FWHM of the bend along the arm
EXTENSION = 0.015  # m, growth of the proximal module
DEFAULT_WEIGHTS = (0.7, 0.3)  # (bend, elongation)
N_T = pipeline.N_T  # time samples of a movement: 51, as the octopus demonstration
# speed fit window (fraction of the movement): after the DS's start-up (~kV/kP = 0.1) and
# before the bend's front leaves the tip; stiffflop_learning.primitives.peak_speed
SPEED_WINDOW = (0.3, 0.8)
RUN_NAMES = ("bend", "elongation", "combination")
VIDEO_FILE, FIGURE_FILE, REPORT_FILE = "primitives.mp4", "primitives.png", "report.json"


def parse_weights(text: str) -> tuple[float, float]:
    """'0.7,0.3' -> (0.7, 0.3): two finite weights >= 0, not both zero (one line if not)."""
    allowed = "two comma-separated weights (bend, elongation), finite, >= 0 and not both zero"
    try:
        weights = tuple(float(part) for part in str(text).split(","))
    except ValueError:
        raise UserInputError(f"--weights {text!r} is not numbers; give {allowed}") from None
    if len(weights) != 2:
        raise UserInputError(f"--weights {text!r} has {len(weights)} values; give {allowed}")
    if not all(math.isfinite(w) and w >= 0 for w in weights) or not any(weights):
        raise UserInputError(f"--weights {text!r}; give {allowed}")
    return weights


def build_primitives(n_modules: int, duration: float, weights) -> dict:
    """{"bend", "elongation", "combination"} for a ``n_modules``-module arm over ``duration`` s."""
    arm = prim.Arm(length=n_modules * MODULE_LENGTH, duration=duration)
    bend = prim.bend_propagation(arm, speed=arm.length / duration, turn=BEND_TURN, width=BEND_WIDTH)
    elong = prim.elongation(arm, extension=EXTENSION, proximal_length=MODULE_LENGTH)
    return {"bend": bend, "elongation": elong, "combination": prim.combine([bend, elong], weights)}


class Player:
    """The shipped model and one ``CCController`` that plays every primitive, with the main
    experiment's ``config`` (settle, tail, initial state, feasibility)."""

    def __init__(self, config: ExperimentConfig):
        self.config = config
        self.arm = experiment_arm(config)
        self.model, self.controller, self.model_path = self.arm

    def target(self, primitive, t: np.ndarray) -> dict:
        """The primitive reproduced (eq. 4) and retargeted: x, offsets, cc, n_limited (L or
        beta entries clipped to the hard limits).  Refused (``InfeasibleTargetError``) where
        the pressure-feasible projection would move the tip by more than the limit."""
        from stiffflop_sim.errors import InfeasibleTargetError
        from stiffflop_sim.kinematics import cc as kinematics
        from stiffflop_sim.run.trajectory import DEFAULT_MAX_TIP_SHIFT

        x = primitive.reproduce(t)
        offsets = np.maximum(x[..., prim.DELTA_L], 0.0)  # a link length cannot be negative
        robot = task.robot_limits()
        cc, n_limited = retarget.to_modules_with_report(
            x[..., :3], offsets, robot.n_modules, **robot.clip_options()
        )
        feasible, _ = self.controller.make_feasible(cc)  # kept: the run projects it once
        shift = 1e3 * np.linalg.norm(
            kinematics.tip_pose(feasible)[0] - kinematics.tip_pose(cc)[0], axis=-1
        )
        limit_mm = 1e3 * DEFAULT_MAX_TIP_SHIFT
        if shift.max() > limit_mm:
            raise InfeasibleTargetError(
                f"the {primitive.name} primitive leaves the robot's pressure-feasible workspace:"
                f" reaching it would move the tip by up to {shift.max():.1f} mm (at t ="
                f" {t[np.argmax(shift)]:g}), more than the {limit_mm:g} mm"
                " allowed; lower --weights"
            )
        return {"x": x, "offsets": offsets, "cc": cc, "n_limited": n_limited}

    def run(self, cc: np.ndarray, t: np.ndarray):
        """The ``RunRecord`` of cc (T, K, 3) on the normalised grid t, as the experiment's."""
        return experiment_run(self.arm, self.config, cc, t)


def play(primitive, player: Player, t: np.ndarray, target: dict) -> dict:
    """Run one primitive's ``target`` (``Player.target``); returns its surfaces, cc, record
    and report (``primitive_report.primitive_report``)."""
    from stiffflop_learning.experiment.studies.primitive_report import primitive_report

    record = player.run(target["cc"], t)
    report = primitive_report(primitive, t, target, record, SPEED_WINDOW)
    return {"x": target["x"], "cc": target["cc"], "record": record, "report": report}


def run(
    out: pathlib.Path,
    weights,
    *,
    duration: float,
    video: bool,
    force: bool,
    model: str | None = None,
) -> dict:
    """Play the three primitives and write the outputs into ``out``; returns the report.
    ``model``: the arm (``--model``: a model folder or a scene file; None: the shipped one)."""
    from stiffflop_learning.experiment.studies import primitive_figures
    from stiffflop_sim.atomic import atomic_write_json
    from stiffflop_sim.output import out_folder
    from stiffflop_sim.video import render
    from stiffflop_sim.video.framing import check_camera

    if not (math.isfinite(duration) and duration > 0):
        raise UserInputError(f"--duration {duration} s; must be finite and > 0")
    files = [REPORT_FILE, FIGURE_FILE] + [f"{name}_run" for name in RUN_NAMES]
    out = out_folder(out, files + ([VIDEO_FILE] if video else []), force)
    arm = {} if model is None else task.model_settings(model)
    config = ExperimentConfig(motion_duration=duration, **arm)
    player = Player(config)
    settings = VideoOptions()
    if video:  # checked before anything runs
        check_camera(player.model, settings.camera)
        render.check_size(player.model, settings.width, settings.height)
    models = build_primitives(config.n_modules, duration, weights)
    t = np.linspace(0.0, 1.0, N_T)
    targets = {name: player.target(models[name], t) for name in RUN_NAMES}  # all checked first
    played = {name: play(models[name], player, t, targets[name]) for name in RUN_NAMES}
    for name in RUN_NAMES:
        played[name]["record"].save(out / f"{name}_run")
    report = {
        "format": REPORT_FORMAT,
        "version": REPORT_VERSION,
        "weights": {"bend": weights[0], "elongation": weights[1]},
        "duration_s": duration,
        "arm": {"length_m": models["bend"].arm.length, "n_links": models["bend"].arm.n_links},
        "settle_s": config.settle,
        "initial": config.initial,
        "primitives": {name: played[name]["report"] for name in RUN_NAMES},
    }
    report["primitives"]["combination"]["design"] = {"weights": list(weights)}
    primitive_figures.plot_primitives(out / FIGURE_FILE, models, played, t, player.model)
    if video:
        primitive_figures.write_video(out / VIDEO_FILE, player.model, played, settings)
    elif force:
        (out / VIDEO_FILE).unlink(missing_ok=True)  # it would show the runs overwritten
    atomic_write_json(out / REPORT_FILE, report)
    return report


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Options of ``stiffflop primitives``."""
    parser.add_argument(
        "--out", type=pathlib.Path, required=True, help="output folder; created if missing"
    )
    parser.add_argument(
        "--weights",
        default=",".join(f"{w:g}" for w in DEFAULT_WEIGHTS),
        help="weights of the bend and the elongation in the combination, 'BEND,ELONGATION'"
        " (default: %(default)s)",
    )
    parser.add_argument(
        "--duration",
        type=float,
        default=ExperimentConfig().motion_duration,
        help="seconds each primitive lasts (default: %(default)s)",
    )
    parser.add_argument(
        "--force", action="store_true", help="overwrite this command's files in --out"
    )
    parser.add_argument("--no-video", action="store_true", help=f"skip {VIDEO_FILE}")
    parser.add_argument(
        "--model",
        default=None,
        help="your arm: a model folder or a scene file (default: the shipped arm)",
    )
    return parser


def main(args: argparse.Namespace) -> int:
    """Run the command from parsed arguments; prints one line per primitive."""
    weights = parse_weights(args.weights)
    report = run(
        pathlib.Path(args.out),
        weights,
        duration=args.duration,
        video=not args.no_video,
        force=args.force,
        model=args.model,
    )
    for name, entry in report["primitives"].items():
        tip = entry["cc_vs_physics"]["tip_error_mm"]
        span = ", ".join(f"{v:.1f}" for v in entry["tip_path_extent_mm"]["span"])
        speed = entry.get("bend_speed_m_per_s")
        extra = f", bend speed {speed['measured_on_surfaces']:.4f} m/s" if speed else ""
        print(
            f"{name}: tip path span ({span}) mm, CC vs physics tip error rms {tip['rms']:.2f}"
            f" mm, max {tip['max']:.2f} mm{extra}"
        )
    written = [REPORT_FILE, FIGURE_FILE] + ([] if args.no_video else [VIDEO_FILE])
    names = ", ".join(written + [f"{name}_run/" for name in RUN_NAMES])
    print(f"wrote {names} in {pathlib.Path(args.out)}")
    return 0

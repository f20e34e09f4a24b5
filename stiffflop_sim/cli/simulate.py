"""``stiffflop simulate``: run a constant-curvature trajectory (a file, or a built-in demo) on
the physics, and write its record (``run.npz``, ``summary.json``) and, with ``--video``, its
video."""

from __future__ import annotations

import argparse
import sys

from stiffflop_sim.choices import DEMOS, FEASIBILITY_MODES, INITIAL_STATES
from stiffflop_sim.cli.options import (
    EXIT_UNSTABLE,
    add_model,
    add_out,
    add_video_options,
    check_video,
    load_scene,
    video_defaults,
)
from stiffflop_sim.cli.render import render_into
from stiffflop_sim.errors import SimulationUnstableError, UserInputError
from stiffflop_sim.model.scenes import SCENES
from stiffflop_sim.output import out_folder
from stiffflop_sim.run.trajectory import DEFAULT_MAX_TIP_SHIFT

__all__ = ["add_arguments", "main"]

DEFAULT_MAX_TIP_SHIFT_MM = 1e3 * DEFAULT_MAX_TIP_SHIFT  # --max-tip-shift is in mm
# the built-in trajectories that need a scene other than the arm alone: press pushes into tissue
DEMO_SCENES = {"press": "tissue"}


def add_arguments(sim: argparse.ArgumentParser) -> None:
    """The options of ``stiffflop simulate``."""
    src = sim.add_mutually_exclusive_group(required=True)
    src.add_argument("trajectory", nargs="?", help="TRAJ.npz with t (T,) s and cc (T, K, 3)")
    src.add_argument(
        "--demo",
        choices=DEMOS,
        help="built-in trajectory (press: into the tissue; it runs in the tissue scene)",
    )
    add_out(sim, "run.npz, summary.json, video.mp4 with --video")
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
    add_model(scene, "the shipped arm, in --scene")
    sim.add_argument("--video", action="store_true", help="also render video.mp4 into --out")
    add_video_options(sim)


def _check_unused_video_options(args: argparse.Namespace) -> None:
    """Refuse video options that would be silently ignored: given without ``--video``."""
    if args.video:
        return
    given = [
        "--" + name.replace("_", "-")
        for name, default in video_defaults().items()
        if getattr(args, name) != default
    ]
    if given:
        raise UserInputError(
            f"{', '.join(given)} set{'s' if len(given) == 1 else ''} the video, which "
            "simulate writes only with --video: add --video or leave "
            f"{'it' if len(given) == 1 else 'them'} out"
        )


def main(args: argparse.Namespace) -> int:
    _check_unused_video_options(args)
    from stiffflop_sim.control import controller_for
    from stiffflop_sim.physics.layout import ArmLayout
    from stiffflop_sim.run import RunOptions, locate_model, run
    from stiffflop_sim.run import trajectory as trajectory_module

    needed = DEMO_SCENES.get(args.demo)
    scene = args.scene or needed or "default"
    if needed and scene != needed:
        raise UserInputError(
            f"--demo {args.demo} presses into the {needed} scene; --scene {scene} has none "
            f"(leave --scene out, or pass --scene {needed})"
        )
    from_file = None if args.demo else trajectory_module.read_trajectory(args.trajectory)
    model_file = args.model
    if model_file is None and args.scene is None and from_file and from_file.model:
        # the model the trajectory was made for (policy.npz of a K-module arm names it)
        model_file = locate_model(from_file.model, f"the model of {args.trajectory}")
    model, model_path = load_scene(model_file, scene)
    layout = ArmLayout(model)
    if needed == "tissue" and layout.contact_sensor is None:
        raise UserInputError(
            f"--demo {args.demo} presses into tissue; --model {args.model} has no tissue "
            "(use --scene tissue, or a tissue scene file)"
        )
    if args.demo:
        t, cc = trajectory_module.demo_trajectory(
            args.demo, n_modules=layout.n_modules, rest_length=float(layout.rest_length[0])
        )
        trajectory = trajectory_module.Trajectory(t, cc)
    else:
        trajectory = from_file
        if trajectory.cc.shape[1] != layout.n_modules:
            raise UserInputError(
                f"'cc' in {args.trajectory} has K={trajectory.cc.shape[1]} modules; the model "
                f"{model_path} has {layout.n_modules}"
            )
    duration = trajectory.duration if args.duration is None else args.duration
    settle = trajectory.settle if args.settle is None else args.settle
    if duration is not None and not (duration >= 0):
        raise UserInputError(f"--duration {duration} s must be >= 0")
    if settle is not None and not (settle >= 0):
        raise UserInputError(f"--settle {settle} s must be >= 0")
    if not args.max_tip_shift >= 0:  # checked in the unit given (mm), NaN refused too
        raise UserInputError(f"--max-tip-shift {args.max_tip_shift} mm; must be >= 0 (inf: any)")
    if args.video:
        check_video(model, args)
    files = ["run.npz", "summary.json"] + (["video.mp4"] if args.video else [])
    out = out_folder(args.out, files, args.force)
    if args.force and not args.video:
        (out / "video.mp4").unlink(missing_ok=True)  # it would show the run overwritten
    try:
        options = RunOptions(
            duration=duration,
            settle=settle or 0.0,
            initial=args.initial or trajectory.initial or "home",
            max_tip_shift=1e-3 * args.max_tip_shift,
            progress=sys.stderr.isatty(),
            model_file=model_path,
        )
        controller = controller_for(
            model,
            model_path,
            strict=args.strict,
            feasibility=args.feasibility or trajectory.feasibility or "tip",
        )
        record = run(controller, trajectory, options)
    except SimulationUnstableError as exc:
        if exc.record is not None:
            exc.record.save(out)
        print(f"stiffflop: error: {exc}; partial record written to {out}", file=sys.stderr)
        return EXIT_UNSTABLE
    record.save(out)
    s = record.summary
    print(
        f"wrote {out}/run.npz: {s['n_steps']} steps, tip error rms {s['tip_error_mm']['rms']:.3f}"
        f" mm, max {s['tip_error_mm']['max']:.3f} mm, final {s['tip_error_mm']['final']:.3f} mm,"
        f" clipped targets {s['n_clipped_targets']} (tip moved by up to"
        f" {s['projection_tip_shift_mm']:.2f} mm), {s['real_time_factor']:.1f}x real time"
    )
    if args.video:
        return render_into(out, out / "video.mp4", args, trail=True)
    return 0

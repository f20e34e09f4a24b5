"""The ``stiffflop`` commands: what each does once its options are parsed (``cli``).

Every command writes into the folder ``--out`` names (created if missing) and refuses to
overwrite its own files there without ``--force``; every option, and where each file will be
written (``output.out_folder``), is checked before any work starts.
"""

from __future__ import annotations

import json
import pathlib
import sys

from stiffflop_sim.errors import SimulationUnstableError, UserInputError
from stiffflop_sim.output import out_folder

EXIT_UNSTABLE = 3
# The largest tip shift (mm) that moving infeasible targets may cause before `simulate` calls it
# an error: the projection of a real trajectory moves the tip by at most 0.02 mm (the octopus
# imitation) to a few mm (a target at the edge of the workspace); a target given in mm or
# degrees moves it by centimetres to metres.
DEFAULT_MAX_TIP_SHIFT_MM = 5.0


def _check_video(model, args) -> None:
    """The video options, against the scene: its cameras and its offscreen buffer."""
    from stiffflop_sim.video.framing import check_camera
    from stiffflop_sim.video.render import check_size

    check_camera(model, args.camera)
    check_size(model, args.width, args.height)


def _load(path, scene: str = "default"):
    from stiffflop_sim.model import generator as model_mod

    path = pathlib.Path(path) if path else model_mod.scene_path(scene)
    return model_mod.load_model(path), path


# the built-in trajectories that need a scene other than the arm alone: press pushes into tissue
DEMO_SCENES = {"press": "tissue"}


def _cmd_simulate(args) -> int:
    from stiffflop_sim.physics.layout import ArmLayout
    from stiffflop_sim.run import simulate
    from stiffflop_sim.run import trajectory as trajectory_module
    from stiffflop_sim.run.record import locate_model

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
    model, model_path = _load(model_file, scene)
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
        _check_video(model, args)
    files = ["run.npz", "summary.json"] + (["video.mp4"] if args.video else [])
    out = out_folder(args.out, files, args.force)
    if args.force and not args.video:
        (out / "video.mp4").unlink(missing_ok=True)  # it would show the run overwritten
    try:
        record = simulate.run_trajectory(
            model,
            trajectory.t,
            trajectory.cc,
            duration=duration,
            strict=args.strict,
            feasibility=args.feasibility or trajectory.feasibility or "tip",
            model_file=model_path,
            settle=settle or 0.0,
            progress=sys.stderr.isatty(),
            stiffness=trajectory.stiffness,
            tip_force=trajectory.tip_force,
            initial=args.initial or trajectory.initial or "home",
            max_tip_shift=1e-3 * args.max_tip_shift,
        )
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
        return _render(out, out / "video.mp4", args, trail=True)
    return 0


def _render(run_dir, out, args, *, trail: bool, model=None) -> int:
    from stiffflop_sim.video import RenderOptions, VideoOptions, render_run

    video = VideoOptions(
        fps=args.fps,
        width=args.width,
        height=args.height,
        camera=args.camera,
        overlay=not args.no_overlay,
    )
    options = RenderOptions(video=video, trail=trail)
    info = render_run(run_dir, out, options, model_path=model, progress=sys.stderr.isatty())
    print(f"wrote {info['path']}: {info['frames']} frames at {info['fps']:g} fps")
    return 0


def _cmd_render(args) -> int:
    from stiffflop_sim.model import generator as model_mod
    from stiffflop_sim.video.render import load_run, run_model_path

    _, summary = load_run(pathlib.Path(args.run_dir))
    path = run_model_path(pathlib.Path(args.run_dir), summary, args.model)
    model = model_mod.load_model(path)
    _check_video(model, args)
    out = out_folder(args.out or args.run_dir, ["video.mp4"], args.force)
    return _render(args.run_dir, out / "video.mp4", args, trail=not args.no_trail, model=path)


def _write_json(path, blob) -> None:
    from stiffflop_sim.atomic import atomic_write_json

    atomic_write_json(path, blob)


def _cmd_bench(args) -> int:
    from stiffflop_sim.probes import bench

    out = out_folder(args.out, ["bench.json"], args.force) if args.out else None
    model, _ = _load(None)
    report = bench.run_benchmark(model, seconds=args.seconds, repeats=args.repeats)
    report.pop("samples")
    print(json.dumps(report, indent=2))
    if out is not None:
        _write_json(out / "bench.json", report)
        print(f"wrote {out / 'bench.json'}")
    return 0


def _cmd_tip_errors(args) -> int:
    import time

    import numpy as np

    from stiffflop_sim.control.controller import CCController
    from stiffflop_sim.probes import tip_errors as regression

    names = ["tip_errors.json", *TIP_ERROR_FIGURES]
    out = out_folder(args.out, names, args.force) if args.out else None
    model, _ = _load(None)
    ctl = CCController(model)
    start = time.perf_counter()
    targets = regression.random_feasible_targets(ctl, args.targets, seed=args.seed)
    errors = regression.static_tip_errors(model, targets, hold=args.hold, controller=ctl)
    static_wall = time.perf_counter() - start
    sweep = regression.dynamic_sweep(model, controller=ctl)
    dynamic = sweep.summary
    report = {
        "static": {
            "n_targets": int(args.targets),
            "seed": int(args.seed),
            "hold_s": args.hold,
            "final_tip_error_mm": {
                "median": float(np.median(errors)),
                "p95": float(np.percentile(errors, 95)),
                "max": float(errors.max()),
                "mean": float(errors.mean()),
            },
            "wall_time_s": static_wall,
        },
        "dynamic_sweep": {
            "tip_error_mm": dynamic["tip_error_mm"],
            "n_clipped_targets": dynamic["n_clipped_targets"],
            "real_time_factor": dynamic["real_time_factor"],
        },
    }
    print(json.dumps(report, indent=2))
    if out is not None:
        _write_json(out / "tip_errors.json", report)
        written = _tip_error_figures(out, errors, sweep)
        print(f"wrote {out / 'tip_errors.json'} and {', '.join(p.name for p in written)}")
    return 0


TIP_ERROR_FIGURES = ("static_errors.png", "sweep_error.png", "sweep_paths.png")


def _tip_error_figures(out, errors, sweep) -> list:
    from stiffflop_sim.probes.tip_error_figures import write_tip_error_figures

    return write_tip_error_figures(out, errors, sweep)


def _cmd_calibrate(args) -> int:
    from stiffflop_sim.physics import calibration_files
    from stiffflop_sim.physics import identify as identify_module

    model, path = _load(args.model)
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
        target = shipped.get(pathlib.Path(path).resolve())
        if target is None:
            raise UserInputError(
                f"--write only applies to a shipped models/stiffflop*/scene.xml, not {path}"
            )
        _check_source_checkout(target.parent)
        if calibration_files.write_calibration(cmap, target):
            print(f"wrote {target}")
        else:
            print(f"{target} already holds this map (to the identification's round-off): kept")
    return 0


def _calibration_current(folder: pathlib.Path, model) -> bool:
    from stiffflop_sim.physics import calibration_files
    from stiffflop_sim.physics.layout import model_fingerprint

    path = folder / "calibration.json"
    if not path.is_file():
        return False
    stored = calibration_files._read(path, missing_ok=False)
    return stored is not None and stored.fingerprint == model_fingerprint(model)


def _cmd_model(args) -> int:
    from stiffflop_sim.model import generator as model_mod
    from stiffflop_sim.model import resources
    from stiffflop_sim.physics import calibration_files
    from stiffflop_sim.physics import identify as identify_module

    n_modules = getattr(args, "modules", resources.DEFAULT_MODULES)
    params = model_mod.arm_params(n_modules)
    folder = resources.model_dir(n_modules)
    if args.describe:
        from stiffflop_sim.params import describe

        described = describe(params)
        described["workspace"] = _workspace(model_mod.load_model(resources.scene_xml(n_modules)))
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
    _check_source_checkout(folder)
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


def _workspace(model) -> dict:
    """The real limits of the shipped model: the allowed pressure band, and the lengths it holds
    straight and at the largest bend (gravity aside), per module."""
    import numpy as np

    from stiffflop_sim.control.controller import CCController

    ctl = CCController(model)
    limits = ctl.limits
    # the largest bend that some length holds in every bending direction (bisection)
    low, high = 0.0, float(limits.bend_cap.min())
    for _ in range(30):
        middle = 0.5 * (low + high)
        low, high = (
            (middle, high)
            if np.isfinite(limits.length_range(ctl.map, middle)).all()
            else (low, middle)
        )
    ranges = {
        "length_range_straight_m": (0.0, "equal chamber pressures in the band"),
        "length_range_at_pi_over_3_m": (np.pi / 3, "every bending direction in the band"),
        "length_range_at_largest_bend_m": (low, "every bending direction in the band"),
    }
    out = {
        "pressure_band_Pa": {
            "value": [float(limits.lo.min()), float(limits.hi.max())],
            "unit": "Pa",
            "source": "5 % of p_max kept free at each end for feedback (ControllerGains)",
        },
        "largest_bend_all_directions_rad": {
            "value": low,
            "unit": "rad",
            "source": "the largest beta at which some length holds every alpha in the band",
        },
    }
    for name, (beta, how) in ranges.items():
        out[name] = {
            "value": limits.length_range(ctl.map, beta).tolist(),
            "unit": "m",
            "source": f"per module, gravity aside: {how} (chamber map)",
        }
    return out


def _check_source_checkout(folder: pathlib.Path) -> None:
    """Regenerating the model writes the source folder: never into an installed package."""
    if "site-packages" in folder.parts or "dist-packages" in folder.parts:
        raise UserInputError(
            f"the model folder {folder} belongs to an installed package; regenerate the model "
            "in a source checkout (pip install -e .)"
        )


HANDLERS = {
    "simulate": _cmd_simulate,
    "render": _cmd_render,
    "bench": _cmd_bench,
    "tip-errors": _cmd_tip_errors,
    "calibrate": _cmd_calibrate,
    "model": _cmd_model,
}

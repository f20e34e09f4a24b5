"""``stiffflop render``: a run folder of ``simulate`` to ``video.mp4``, offscreen through EGL."""

from __future__ import annotations

import argparse
import pathlib
import sys

from stiffflop_sim.cli.options import add_model, add_out, add_video_options, check_video
from stiffflop_sim.output import out_folder

__all__ = ["add_arguments", "main", "render_into"]


def add_arguments(ren: argparse.ArgumentParser) -> None:
    """The options of ``stiffflop render``."""
    ren.add_argument("run_dir", help="a run folder (run.npz, summary.json) of 'simulate'")
    add_out(ren, "video.mp4; default: the run folder", required=False)
    add_model(ren, "the scene its summary.json names, or the shipped scene with its bytes")
    ren.add_argument("--no-trail", action="store_true", help="do not draw the tip trail")
    add_video_options(ren)


def render_into(run_dir, out, args, *, trail: bool, model=None) -> int:
    """Render the run folder ``run_dir`` to the file ``out`` with the video options of ``args``."""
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


def main(args: argparse.Namespace) -> int:
    from stiffflop_sim.model import generator as model_mod
    from stiffflop_sim.video.render import load_run, run_model_path

    _, summary = load_run(pathlib.Path(args.run_dir))
    path = run_model_path(pathlib.Path(args.run_dir), summary, args.model)
    model = model_mod.load_model(path)
    check_video(model, args)
    out = out_folder(args.out or args.run_dir, ["video.mp4"], args.force)
    return render_into(args.run_dir, out / "video.mp4", args, trail=not args.no_trail, model=path)

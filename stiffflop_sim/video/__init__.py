"""Video: offscreen rendering of run records through EGL.

- ``render``: frames and ``video.mp4`` of a run folder (``render_frames``, ``render_run``);
- ``options``: what a video shows and its defaults (``VideoOptions``, ``RenderOptions``);
- ``framing``: cameras and framing; ``overlay``: text, labels, jamming colour, force arrows.

A newcomer opens ``render`` first.  The names below are the stage's public API; callers
outside ``video/`` import them from here.  Importing the stage loads mujoco and numpy, not
matplotlib, tqdm or imageio (those load when a frame is drawn or a video written).
"""

from stiffflop_sim.video.framing import camera_names, check_camera
from stiffflop_sim.video.options import DEFAULT_RENDER, DEFAULT_VIDEO, RenderOptions, VideoOptions
from stiffflop_sim.video.overlay import LabelStyle
from stiffflop_sim.video.render import (
    GLUnavailableError,
    RunStates,
    check_size,
    frame_indices,
    load_run,
    open_renderer,
    render_frames,
    render_run,
    run_model_path,
    write_video,
)

__all__ = [
    "DEFAULT_RENDER",
    "DEFAULT_VIDEO",
    "GLUnavailableError",
    "LabelStyle",
    "RenderOptions",
    "RunStates",
    "VideoOptions",
    "camera_names",
    "check_camera",
    "check_size",
    "frame_indices",
    "load_run",
    "open_renderer",
    "render_frames",
    "render_run",
    "run_model_path",
    "write_video",
]

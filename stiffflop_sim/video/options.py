"""The options of a video, and their defaults: the one place every command and API that writes
one (``stiffflop simulate --video``, ``render``, ``reproduce``'s reach.mp4, ``primitives``)
takes them from.

- ``VideoOptions``: what any video file needs (frame rate, size, camera, overlay);
- ``RenderOptions``: what ``render.render_frames`` and ``render.render_run`` draw beyond the
  recorded states: the video's options, the trails and the static markers with their labels.

Both are frozen and keyword-only (``RenderOptions(video=VideoOptions(fps=10), trail=False)``),
so a call names what it changes and ``dataclasses.replace`` derives one from another.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from stiffflop_sim.errors import UserInputError

__all__ = ["DEFAULT_RENDER", "DEFAULT_VIDEO", "RenderOptions", "VideoOptions"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class VideoOptions:
    """Frame rate (1/s), size (px, even: yuv420p), camera of the scene (or ``free``, an
    overview) and whether the frames carry the overlay (time, labels, tip ring).  640 x 480 at
    30 fps: the scenes' offscreen buffer holds it, and Mesa's llvmpipe renders it at 5-10 frames
    per second here.  Checked where the model is known (``render.check_size``,
    ``framing.check_camera``) and where the frames are timed (``render.frame_indices``)."""

    fps: float = 30.0
    width: int = 640
    height: int = 480
    camera: str = "perspective"
    overlay: bool = True


DEFAULT_VIDEO = VideoOptions()


Point = tuple[float, float, float]


@dataclasses.dataclass(frozen=True, kw_only=True)
class RenderOptions:
    """What a rendered video shows beyond the recorded states, checked when built.

    - ``video``: frame rate, size, camera and overlay (``VideoOptions``);
    - ``trail``: draw the last ``trail_seconds`` s (finite, >= 0) of the measured tip (orange,
      fading) and of the target tip (green) as lines;
    - ``markers``: static points (M, 3) m in the robot base frame, drawn as magenta spheres
      with a drop line to the floor; stored as a tuple of (x, y, z) floats (the same float64
      values, and hashable); None: no markers;
    - ``marker_labels``: the markers' names on screen (M strings, with the overlay), or None.
    """

    video: VideoOptions = DEFAULT_VIDEO
    trail: bool = True
    trail_seconds: float = 1.5
    markers: Sequence[Point] | None = None
    marker_labels: Sequence[str] | None = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.trail_seconds) and self.trail_seconds >= 0):
            raise UserInputError(f"trail_seconds={self.trail_seconds} must be finite and >= 0")
        if self.markers is not None:
            points = np.asarray(self.markers, dtype=float)
            if points.ndim != 2 or points.shape[1] != 3:
                raise UserInputError(f"markers has shape {points.shape}; expected (M, 3)")
            if not np.isfinite(points).all():
                raise UserInputError("markers has non-finite values; all must be finite")
            object.__setattr__(self, "markers", tuple(tuple(map(float, p)) for p in points))
        if self.marker_labels is not None:
            labels = tuple(str(label) for label in self.marker_labels)
            count = 0 if self.markers is None else len(self.markers)
            if len(labels) != count:
                raise UserInputError(f"{len(labels)} marker_labels given for {count} markers")
            object.__setattr__(self, "marker_labels", labels)

    def marker_points(self) -> np.ndarray | None:
        """The markers as an array (M, 3) m, base frame; None where there are none."""
        return None if self.markers is None else np.array(self.markers, dtype=float).reshape(-1, 3)


DEFAULT_RENDER = RenderOptions()

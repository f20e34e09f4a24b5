"""The options of a video, and their defaults: the one place every command and API that writes
one (``stiffflop simulate --video``, ``render``, ``reproduce``'s reach.mp4, ``primitives``)
takes them from."""

from __future__ import annotations

import dataclasses

__all__ = ["DEFAULT_VIDEO", "VideoOptions"]


@dataclasses.dataclass(frozen=True)
class VideoOptions:
    """Frame rate (1/s), size (px, even: yuv420p), camera of the scene (or ``free``, an
    overview) and whether the frames carry the overlay (time, labels, tip ring).  640 x 480 at
    30 fps: the scenes' offscreen buffer holds it, and Mesa's llvmpipe renders it at 5-10 frames
    per second here."""

    fps: float = 30.0
    width: int = 640
    height: int = 480
    camera: str = "perspective"
    overlay: bool = True


DEFAULT_VIDEO = VideoOptions()

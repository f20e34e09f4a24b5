"""Video: offscreen rendering of run records through EGL.

- ``render``: frames and ``video.mp4`` of a run folder;
- ``framing``: cameras and framing; ``overlay``: text, labels, jamming colour, force arrows.

A newcomer opens ``render`` first.
"""

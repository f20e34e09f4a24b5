"""STIFF-FLOP soft surgical robot in MuJoCo: model, physics, control, rendering, RL task.

Importing the package chooses the GL backend, in this one place: ``MUJOCO_GL`` defaults to
``egl``, headless offscreen rendering (Mesa llvmpipe on a machine without a GPU, no display
needed). mujoco and dm_control read ``MUJOCO_GL`` once, when they are first imported, so it
is set here, before any module of the package imports them. A user who set ``MUJOCO_GL``
(osmesa, glfw) keeps their choice.
"""

import os
from importlib.metadata import PackageNotFoundError, version

os.environ.setdefault("MUJOCO_GL", "egl")

try:
    __version__ = version("stiffflop-sim")
except PackageNotFoundError:  # a checkout on sys.path, not installed
    __version__ = "0+unknown"

"""A family of synthetic arm recordings, each stressing one thing the experiment must survive.

Every member returns backbone points (T, N, 3) in metres, base at index 0, the format of
``octopus.save_recording`` / ``octopus.load_recording`` (``docs/modules_and_recordings.md``).
They are built as ``octopus.generate_reach`` is: per-link Euler angles
``[theta_z, theta_y, theta_x]`` (relative to the previous link, zero = straight along +z) and
link lengths, turned into points by ``surfaces.from_surfaces``.  The curvature of a bend in a
plane at angle ``psi`` from the y-z plane is split as ``theta_x = kappa cos(psi) du``,
``theta_y = kappa sin(psi) du`` (the minimal-twist frames of ``surfaces``: the plane angle is
then measured in the parallel-transported frame).

Members (``RECORDINGS``: name -> (function, one-line description)):

- ``planar_bend``: the reference of the family; the other one-factor members change only one
  thing of it (time warp, noise, units, arm length and sampling);
- ``helix``, ``turning_plane``, ``elongation``: other shapes (torsion along the arm, a bend
  plane that turns in time with proximal elongation, as the user's report, pure stretch);
- ``fast``, ``slow_start``: the planar bend under a time warp;
- ``noisy``: the planar bend with seeded tracking noise;
- ``planar_bend_mm``: the planar bend in millimetres;
- ``short_arm``, ``long_arm``: the planar bend at other raw lengths, point and frame counts.

All members are deterministic (the noise is drawn from ``numpy.random.default_rng(seed)``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from stiffflop_learning.octopus import minimum_jerk
from stiffflop_learning.surfaces import from_surfaces

__all__ = [
    "RECORDINGS",
    "elongation",
    "fast",
    "helix",
    "long_arm",
    "noisy",
    "planar_bend",
    "planar_bend_mm",
    "short_arm",
    "slow_start",
    "turning_plane",
]

# Sampling of the reference: the built-in reach's 100 x 100 (a tracked arm of ~100 points per
# frame, Zelman et al. 2013), so only the motion differs from the octopus.
N_POINTS, N_FRAMES = 100, 100
ARM_LENGTH = 0.20  # m: the built-in reach's rest length (rescaled away by the pipeline)

# Planar bend: the turn of the whole arm grows from a slight start bend to 1.6 rad.  1.6 rad
# over two modules is 0.8 rad each, 38 % of a module's 2 pi / 3 limit: well inside the
# workspace, so this member tests the chain, not the limits.
PLANAR_TURN = (0.2, 1.6)  # rad, total turn at t = 0 and t = 1
# Curvature density rises linearly from base to tip (weight 0.5 + u): a distal-heavy bend
# like an arm curling, which two constant-curvature modules fit only approximately (the first
# module less bent than the second), rather than an exact CC arc.
PLANAR_DISTAL_WEIGHT = 0.5

# Helix: constant curvature whose plane rotates along the arm (torsion).  A half turn of the
# plane over the arm (pi) is the most that two CC modules, one plane each, can follow at all.
HELIX_TURN = (0.3, 1.5)  # rad, total turn at t = 0 and t = 1 (as the planar bend's range)
HELIX_TWIST = (0.0, np.pi)  # rad, plane rotation from base to tip at t = 0 and t = 1

# Turning plane (the user's report): the built-in reach's travelling Gaussian bend (same
# start/end, width and turn, so the goal distances are of the same order) in a plane that
# turns by 90 deg during the movement, with 30 % elongation of the part behind the bend.
BEND_START, BEND_END = 0.15, 0.90  # bend-point arm index at t = 0 and t = 1 (octopus values)
BEND_WIDTH = 0.22  # std of the Gaussian bend in arm index (octopus value)
BEND_TURN = 1.3  # rad: the octopus's start turn, held (the plane's turn is the new factor)
PLANE_TURN = np.pi / 2  # rad: the bend plane's rotation from t = 0 to t = 1
TURNING_STRETCH = 0.30  # proximal elongation: below the octopus's 40 %, which sits near L0 * 1.8

# Elongation alone: a straight arm stretching by 30 % (the robot allows up to 80 % per module,
# L <= 1.8 L0, but its pressure-feasible workspace ends earlier: the octopus's 36 % whole-arm
# stretch is the measured edge at 124 mm, docs/modules_and_recordings.md).
STRETCH = 0.30

# Time warps of the planar bend (progress = minimum_jerk(w(t))):
FAST_POWER = 4  # w = 1 - (1 - t)^4: 76 % of the motion in the first 30 % of the time
SLOW_POWER = 3  # w = t^3: 3 % of the motion by t = 0.3 (a hesitant start), all of it by t = 1

# Tracking noise: 1 mm std per coordinate on a 0.2 m arm (0.5 % of the arm), the level the
# fold check is documented to pass (docs/modules_and_recordings.md), as motion capture of a
# soft arm without markers gives.
NOISE_STD = 1e-3  # m
NOISE_SEED = 0  # default seed: any fixed one; the tests check determinism per seed

MM_PER_M = 1000.0  # the mm recording: same motion, coordinates x 1000

# Short and long arms: the planar bend at a quarter and 2.5x the reference length, sampled
# sparsely (12 points, 16 frames: just above the 8 a degree-7 fit needs, a coarse tracker) and
# densely (250 points, 200 frames: a fine one); the pipeline resamples both to 50 x 51.
SHORT = {"arm_length": 0.05, "n_points": 12, "n_frames": 16}
LONG = {"arm_length": 0.50, "n_points": 250, "n_frames": 200}


def _grids(n_points: int, n_frames: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Time (T, 1) in [0, 1], link mid-point arm index u (n,) and its step du."""
    t = np.linspace(0.0, 1.0, n_frames)[:, None]
    du = 1.0 / (n_points - 1)
    return t, (np.arange(n_points - 1) + 0.5) * du, du


def _bend(kappa: np.ndarray, plane: np.ndarray | float, du: float) -> np.ndarray:
    """Per-link angles (T, n, 3) of a curvature ``kappa`` (rad per unit u) in the plane at
    angle ``plane`` (rad) from the y-z plane."""
    angles = np.zeros(np.broadcast(kappa, plane).shape + (3,))
    angles[..., 2] = kappa * np.cos(plane) * du  # theta_x: bend in the y-z plane
    angles[..., 1] = kappa * np.sin(plane) * du  # theta_y: bend out of it
    return angles


def planar_bend(
    n_points: int = N_POINTS,
    n_frames: int = N_FRAMES,
    *,
    arm_length: float = ARM_LENGTH,
    warp: Callable[[np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """A bend in the y-z plane growing from 0.2 to 1.6 rad (minimum-jerk in time, or in
    ``warp(t)``), heavier towards the tip; no elongation."""
    t, u, du = _grids(n_points, n_frames)
    progress = minimum_jerk(t if warp is None else warp(t))
    turn = PLANAR_TURN[0] + (PLANAR_TURN[1] - PLANAR_TURN[0]) * progress  # (T, 1)
    weight = PLANAR_DISTAL_WEIGHT + u  # integrates to 1 over u in [0, 1]
    return from_surfaces(
        _bend(turn * weight, 0.0, du), np.full(t.shape[:1] + u.shape, du * arm_length)
    )


def helix(n_points: int = N_POINTS, n_frames: int = N_FRAMES) -> np.ndarray:
    """Constant curvature whose plane rotates along the arm: the arm coils from a slight bend
    into half a helical turn."""
    t, u, du = _grids(n_points, n_frames)
    progress = minimum_jerk(t)
    turn = HELIX_TURN[0] + (HELIX_TURN[1] - HELIX_TURN[0]) * progress
    twist = HELIX_TWIST[0] + (HELIX_TWIST[1] - HELIX_TWIST[0]) * progress
    angles = _bend(np.broadcast_to(turn, (n_frames, u.size)), twist * u, du)
    return from_surfaces(angles, np.full((n_frames, u.size), du * ARM_LENGTH))


def turning_plane(n_points: int = N_POINTS, n_frames: int = N_FRAMES) -> np.ndarray:
    """A Gaussian bend travelling from base to tip in a plane that turns by 90 deg, while the
    part behind the bend elongates by 30 % (the user's reported recording)."""
    t, u, du = _grids(n_points, n_frames)
    progress = minimum_jerk(t)
    bend = BEND_START + (BEND_END - BEND_START) * progress
    distance = u - bend
    gaussian = np.exp(-0.5 * (distance / BEND_WIDTH) ** 2) / (BEND_WIDTH * np.sqrt(2 * np.pi))
    angles = _bend(BEND_TURN * gaussian, PLANE_TURN * progress, du)
    behind = 0.5 * (1.0 - np.tanh(distance / (0.5 * BEND_WIDTH)))  # 1 proximal to the bend
    return from_surfaces(angles, du * ARM_LENGTH * (1.0 + TURNING_STRETCH * progress * behind))


def elongation(n_points: int = N_POINTS, n_frames: int = N_FRAMES) -> np.ndarray:
    """A straight arm along +z stretching uniformly by 30 % (no bend at all)."""
    t, u, du = _grids(n_points, n_frames)
    stretch = 1.0 + STRETCH * minimum_jerk(t)  # (T, 1)
    return from_surfaces(
        np.zeros((n_frames, u.size, 3)), du * ARM_LENGTH * stretch * np.ones(u.size)
    )


def fast() -> np.ndarray:
    """The planar bend, front-loaded: 76 % of it within the first 30 % of the time."""
    return planar_bend(warp=lambda t: 1.0 - (1.0 - t) ** FAST_POWER)


def slow_start() -> np.ndarray:
    """The planar bend with a slow start: 3 % of it by t = 0.3."""
    return planar_bend(warp=lambda t: t**SLOW_POWER)


def noisy(seed: int = NOISE_SEED) -> np.ndarray:
    """The planar bend with i.i.d. 1 mm Gaussian tracking noise on every coordinate."""
    points = planar_bend()
    return points + np.random.default_rng(seed).normal(0.0, NOISE_STD, size=points.shape)


def planar_bend_mm() -> np.ndarray:
    """The planar bend with coordinates in millimetres."""
    return planar_bend() * MM_PER_M


def short_arm() -> np.ndarray:
    """The planar bend of a 5 cm arm tracked at 12 points in 16 frames."""
    return planar_bend(**SHORT)


def long_arm() -> np.ndarray:
    """The planar bend of a 50 cm arm tracked at 250 points in 200 frames."""
    return planar_bend(**LONG)


RECORDINGS: dict[str, tuple[Callable[[], np.ndarray], str]] = {
    "planar_bend": (planar_bend, "bend in one plane, 0.2 -> 1.6 rad, distal-heavy (reference)"),
    "helix": (helix, "constant curvature, plane rotating 0 -> 180 deg along the arm"),
    "turning_plane": (
        turning_plane,
        "bend travelling base -> tip, plane turning 90 deg, 30 % proximal elongation",
    ),
    "elongation": (elongation, "straight arm stretching by 30 %, no bend"),
    "fast": (fast, "planar bend, 76 % of the motion in the first 30 % of the time"),
    "slow_start": (slow_start, "planar bend, 3 % of the motion by t = 0.3"),
    "noisy": (noisy, "planar bend + 1 mm tracking noise (seed 0)"),
    "planar_bend_mm": (planar_bend_mm, "planar bend, coordinates in mm"),
    "short_arm": (short_arm, "planar bend, 5 cm arm, 12 points x 16 frames"),
    "long_arm": (long_arm, "planar bend, 50 cm arm, 250 points x 200 frames"),
}

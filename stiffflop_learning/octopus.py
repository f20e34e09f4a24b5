"""Octopus reaching movements: a synthetic generator, file I/O and the paper's pre-processing.

No public octopus arm recording exists (see ``shared/FIELD-NOTES.md``), so
``generate_reach`` builds a reaching movement from the published kinematic
descriptions rather than from measured numbers:

- Gutfreund et al. 1996, J Neurosci 16(22):7297: reaching is a bend that propagates
  from the base of the arm towards the tip, with a bell-shaped bend-point velocity
  profile of nearly invariant shape.
- Sumbre et al. 2001, Science 293:1845: the bend propagation is a stereotyped motor
  programme; the arm proximal to the bend is straight, the distal part is carried along.
- Yekutieli et al. 2005, J Neurophysiol 94:1443: dynamic model of the reaching arm;
  the bend travels along the arm while the part behind it straightens.
- Hanassy 2008, MSc thesis (Hebrew University): 3-D tracking of octopus arms; reaching
  combines bend propagation with elongation of the proximal part of the arm.
- Zelman et al. 2013, Front Comput Neurosci 7:60: arm kinematics as 3-D backbone curves
  of about 100 points per frame, described by curvature/torsion surfaces over
  (time, arm index) and fitted with 2-D Gaussians.

Notation (material coordinate ``u`` in [0, 1] of the generator, base 0, tip 1)

- bend point ``b(t) = b0 + (b1 - b0) m(t)``, ``m(t) = 10 t^3 - 15 t^4 + 6 t^5`` the
  minimum-jerk profile, so the bend-point speed ``b'(t) ~ 30 t^2 (1 - t)^2`` is bell-shaped;
- curvature (rad per unit ``u``) ``kappa = Phi(t) G(u - b(t)) + c H(u - b(t))``: a Gaussian
  bend of total turn ``Phi`` plus a curled distal part (``H`` a smooth step);
- the bending plane is tilted by ``psi(u) = psi0 + psi1 u`` out of the main plane, so the
  arm is mostly planar: ``theta_x`` carries the bend, ``theta_y`` the tilt, ``theta_z``
  the second-order coupling (as the paper's Figure 8);
- stretch ``1 + e_max m(t) (1 - H(u - b(t)))``: the part proximal to the bend elongates;
- the whole arm pivots at the base by ``0.35 m(t)`` rad towards the target, so the
  straightened proximal part points at it.

The arm points along +z at the base (zero angles = straight arm along +z) and bends in
the y-z plane. The parameter values below are chosen to be qualitatively faithful to
those descriptions and to stay inside the STIFF-FLOP workspace after retargeting; they
are not fitted to any recording.

Pre-processing (paper, section "Spatiotemporal representation"): translate the base to
the origin, resample to ``n_t x n_s`` = 50 x 50 in (t, s), smooth with a 2-D polynomial of
degree 7, rescale globally to the robot. See ``preprocess`` for the choices made.
"""

from __future__ import annotations

import csv
import io
import warnings
from pathlib import Path

import numpy as np
from numpy.polynomial import legendre

from stiffflop_learning.surfaces import (
    from_surfaces,
    validate_points,
)
from stiffflop_sim.atomic import atomic_write, read_npz
from stiffflop_sim.errors import UserInputError

__all__ = [
    "CSV_COLUMNS",
    "FOLD_ANGLE",
    "FOLD_WINDOW",
    "check_arm_length",
    "check_backbone",
    "generate_reach",
    "load_recording",
    "minimum_jerk",
    "preprocess",
    "resample",
    "save_recording",
    "smooth_surface",
]

# Synthetic reach (see module docstring). Angles in rad, lengths relative to arm_length.
ARM_LENGTH = 0.20  # m; order of an O. vulgaris arm in the cited lab studies (rescaled away)
BEND_START, BEND_END = 0.15, 0.90  # bend-point arm index at t = 0 and t = 1
BEND_WIDTH = 0.22  # std of the Gaussian bend, in arm index
BEND_TURN = (1.30, 1.00)  # total turn of the bend (rad) at t = 0 and t = 1
DISTAL_CURL = 1.2  # curvature of the distal part, rad per unit arm index
TILT = (0.10, 0.35)  # bending-plane tilt psi0 + psi1 u (rad): the out-of-plane component
MAX_STRETCH = 0.40  # final elongation of the part proximal to the bend (40 %)
BASE_TURN = 0.35  # rad; the whole arm pivots at its base towards the target during the reach
BASE_PIVOT_WIDTH = 0.15  # arm index: the pivot is spread over the proximal arm (half-Gaussian)

# Pre-processing.
MIN_FRAMES, MIN_POINTS = 2, 3  # smallest recording: a movement of a bent chain
CSV_COLUMNS = ("frame", "index", "x", "y", "z")
# A backbone "folds back on itself" where its direction turns by more than FOLD_ANGLE within
# FOLD_WINDOW of its length (checked on the smoothed, resampled backbone, where tracking noise
# is gone: on raw points 1 mm noise alone turns a 2 mm link by up to 178 deg).  90 deg within
# 10 % of the arm is a radius of curvature below 6.4 % of the arm: 3.75x the tightest bend of a
# robot module (2 pi / 3 over half the arm); the built-in reach turns at most 24 deg there.
FOLD_ANGLE = np.pi / 2  # rad
FOLD_WINDOW = 0.10  # fraction of the arm length
MIN_ARM_LENGTH = 1e-6  # m: a frame whose backbone is shorter is an arm of zero length


def minimum_jerk(t) -> np.ndarray:
    """Minimum-jerk profile ``10 t^3 - 15 t^4 + 6 t^5`` (0 -> 1; bell-shaped derivative)."""
    t = np.asarray(t, dtype=float)
    return t**3 * (10.0 - 15.0 * t + 6.0 * t**2)


def _smooth_step(x, width):
    return 0.5 * (1.0 + np.tanh(x / width))


def generate_reach(
    n_points: int = 100,
    n_frames: int = 100,
    *,
    noise_std: float = 0.0,
    seed: int | None = None,
    arm_length: float = ARM_LENGTH,
) -> np.ndarray:
    """Synthetic octopus reaching movement: backbone points (n_frames, n_points, 3) in m.

    Base at the origin, base tangent within 0.03 rad of +z at t = 0; a bend runs from
    ``u = 0.15`` to ``u = 0.90`` with a minimum-jerk (bell-shaped speed) profile while the
    part proximal to it straightens and elongates by up to 40 % (36 % of the whole arm)
    and the distal part stays curled.
    ``arm_length`` is the rest length (m) of the arm. ``noise_std`` (m) adds i.i.d.
    Gaussian noise to every coordinate (tracking noise), drawn from
    ``numpy.random.default_rng(seed)``: the same seed gives bit-identical output.
    """
    for name, value, low in (
        ("n_points", n_points, MIN_POINTS),
        ("n_frames", n_frames, MIN_FRAMES),
    ):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    if not np.isfinite(noise_std) or noise_std < 0.0:
        raise ValueError(f"noise_std must be finite and >= 0 m, got {noise_std}")
    if not np.isfinite(arm_length) or arm_length <= 0.0:
        raise ValueError(f"arm_length must be finite and > 0 m, got {arm_length}")

    t = np.linspace(0.0, 1.0, n_frames)[:, None]  # (T, 1)
    n_links = n_points - 1
    du = 1.0 / n_links
    u = (np.arange(n_links) + 0.5) * du  # link mid-points in arm index, (n,)
    progress = minimum_jerk(t)
    bend = BEND_START + (BEND_END - BEND_START) * progress  # b(t)
    distance = u - bend  # (T, n)
    turn = BEND_TURN[0] + (BEND_TURN[1] - BEND_TURN[0]) * progress  # Phi(t)
    gaussian = np.exp(-0.5 * (distance / BEND_WIDTH) ** 2) / (BEND_WIDTH * np.sqrt(2 * np.pi))
    distal = _smooth_step(distance, 0.5 * BEND_WIDTH)  # H(u - b)
    kappa = turn * gaussian + DISTAL_CURL * distal  # rad per unit u
    tilt = TILT[0] + TILT[1] * u  # psi(u)

    angles = np.zeros((n_frames, n_links, 3))
    angles[..., 2] = kappa * np.cos(tilt) * du  # theta_x: in-plane bend (y-z plane)
    angles[..., 1] = kappa * np.sin(tilt) * du  # theta_y: out-of-plane bend
    # the arm orients towards the target: a pivot spread over the proximal part
    pivot = np.exp(-0.5 * (u / BASE_PIVOT_WIDTH) ** 2)
    angles[..., 2] += BASE_TURN * progress * (pivot / pivot.sum())
    stretch = 1.0 + MAX_STRETCH * progress * (1.0 - distal)  # proximal elongation
    points = from_surfaces(angles, arm_length * du * stretch)

    if noise_std > 0.0:
        rng = np.random.default_rng(seed)
        points = points + rng.normal(0.0, noise_std, size=points.shape)
    return points


# ----------------------------------------------------------------------------- files


def save_recording(path, points) -> Path:
    """Write ``points`` (T, N, 3) to ``path``: ``.npz`` (key ``points``) or ``.csv``.

    The CSV has the header ``frame,index,x,y,z`` and one row per point (frame-major),
    coordinates in metres (``repr``: they read back bit for bit).  Written atomically
    (``stiffflop_sim.atomic``): a kill leaves the old file or the new one.  Returns the path.
    """
    path = Path(path)
    points = validate_points(points, min_frames=MIN_FRAMES, min_points=MIN_POINTS)
    if path.suffix == ".npz":
        atomic_write(path, lambda tmp: _write_npz(tmp, points))
    elif path.suffix == ".csv":
        text = _csv_text(points)  # csv's own "\r\n" line ends, written untranslated
        atomic_write(path, lambda tmp: Path(tmp).write_text(text, newline=""))
    else:
        raise UserInputError(f"{path}: unsupported extension {path.suffix!r}; use .npz or .csv")
    return path


def _write_npz(tmp: str, points: np.ndarray) -> None:
    with open(tmp, "wb") as handle:
        np.savez(handle, points=points)


def _csv_text(points: np.ndarray) -> str:
    stream = io.StringIO(newline="")
    writer = csv.writer(stream)
    writer.writerow(CSV_COLUMNS)
    frames, indices = np.meshgrid(
        np.arange(points.shape[0]), np.arange(points.shape[1]), indexing="ij"
    )
    for f, i, (x, y, z) in zip(frames.ravel(), indices.ravel(), points.reshape(-1, 3), strict=True):
        writer.writerow([int(f), int(i), repr(float(x)), repr(float(y)), repr(float(z))])
    return stream.getvalue()


def _read_csv(path: Path) -> np.ndarray:
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as error:
        raise UserInputError(
            f"{path}: not UTF-8 text at byte {error.start}; a CSV recording is UTF-8 rows "
            f"{','.join(CSV_COLUMNS)}"
        ) from None
    stream = io.StringIO(text, newline=None)
    header = stream.readline().strip().replace(" ", "").split(",")
    if tuple(header) != CSV_COLUMNS:
        raise UserInputError(
            f"{path}: the CSV header must be {','.join(CSV_COLUMNS)}, got {','.join(header)!r}"
        )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "input contained no data": below
            table = np.loadtxt(stream, delimiter=",", ndmin=2)
    except ValueError as error:
        raise UserInputError(f"{path}: malformed CSV row ({_one_line(error)})") from None
    if table.shape[0] == 0 or table.shape[1] != len(CSV_COLUMNS):
        raise UserInputError(
            f"{path}: expected rows of {len(CSV_COLUMNS)} numbers, got {table.shape}"
        )
    frame, index = table[:, 0], table[:, 1]
    if not (
        np.all(np.isfinite(table[:, :2]))
        and np.all(frame == np.round(frame))
        and np.all(index == np.round(index))
        and np.all(table[:, :2] >= 0)
    ):
        raise UserInputError(f"{path}: the frame and index columns must hold integers >= 0")
    n_frames, n_points = int(frame.max()) + 1, int(index.max()) + 1
    if table.shape[0] != n_frames * n_points:
        raise UserInputError(
            f"{path}: rows must cover every (frame, index) pair of {n_frames} frames x "
            f"{n_points} points exactly once, got {table.shape[0]} rows"
        )
    flat = frame.astype(np.int64) * n_points + index.astype(np.int64)  # < rows: no overflow
    if np.unique(flat).size != flat.size:
        raise UserInputError(
            f"{path}: rows must cover every (frame, index) pair of {n_frames} frames x "
            f"{n_points} points exactly once, got {table.shape[0]} rows"
        )
    points = np.empty((n_frames * n_points, 3))
    points[flat] = table[:, 2:]
    return points.reshape(n_frames, n_points, 3)


def _one_line(error: BaseException) -> str:
    return " ".join(str(error).split())


def load_recording(path) -> np.ndarray:
    """Backbone recording (T, N, 3) from ``.npz`` (key ``points``) or ``.csv`` (frame,index,x,y,z).

    Raises FileNotFoundError for a missing file and ``UserInputError`` (a ValueError), one
    line naming the file, for anything else wrong: an unreadable file (not an archive of
    arrays: an object array is never unpickled; not UTF-8), a wrong shape or dtype (integer or
    float), non-finite values or fewer than 2 frames / 3 points.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such recording file")
    if path.suffix == ".npz":
        arrays = read_npz(path, f"{path}: ")
        if "points" not in arrays:
            raise UserInputError(
                f"{path}: no array 'points' in the archive (found {sorted(arrays)})"
            )
        points = arrays["points"]
        if points.dtype.kind not in "iuf":
            raise UserInputError(
                f"{path}: 'points' must be an integer or float array, got dtype {points.dtype}"
            )
    elif path.suffix == ".csv":
        points = _read_csv(path)
    else:
        raise UserInputError(f"{path}: unsupported extension {path.suffix!r}; use .npz or .csv")
    try:
        return validate_points(
            points, name=f"{path}: points", min_frames=MIN_FRAMES, min_points=MIN_POINTS
        )
    except ValueError as error:
        raise UserInputError(str(error)) from None


# ----------------------------------------------------------------------------- checks


def check_arm_length(points, *, min_frames: int = MIN_FRAMES, min_points: int = MIN_POINTS):
    """``points`` (T, N, 3) m checked: enough frames and points, finite, and every frame's
    backbone at least ``MIN_ARM_LENGTH`` long (an arm of zero length cannot be rescaled).
    Returns the array; raises ValueError naming the first bad frame."""
    points = validate_points(points, min_frames=min_frames, min_points=min_points)
    lengths = np.linalg.norm(np.diff(points, axis=1), axis=-1).sum(axis=1)
    short = np.flatnonzero(lengths < MIN_ARM_LENGTH)
    if short.size:
        frame = int(short[0])
        raise ValueError(
            f"the arm has zero length in frame {frame} ({lengths[frame]:.3g} m along its "
            f"backbone; at least {MIN_ARM_LENGTH:g} m required), in {short.size} frame(s)"
        )
    return points


def check_backbone(points) -> np.ndarray:
    """A smoothed backbone (T, n_s, 3) checked not to fold back on itself: within
    ``FOLD_WINDOW`` of its length its direction turns by at most ``FOLD_ANGLE``.  Returns it;
    raises ValueError naming the frame, the arm index s and the turn."""
    points = validate_points(points, min_points=3)
    chords = np.diff(points, axis=1)
    lengths = np.linalg.norm(chords, axis=-1, keepdims=True)
    tangents = chords / np.where(lengths > 0.0, lengths, 1.0)
    n_links = tangents.shape[1]
    window = max(1, int(round(FOLD_WINDOW * n_links)))
    worst, where = 0.0, (0, 0)
    for lag in range(1, min(window, n_links - 1) + 1):
        cosine = np.sum(tangents[:, lag:] * tangents[:, :-lag], axis=-1)
        turn = np.arccos(np.clip(cosine, -1.0, 1.0))
        index = np.unravel_index(int(np.argmax(turn)), turn.shape)
        if turn[index] > worst:
            worst, where = float(turn[index]), (int(index[0]), int(index[1]))
    if worst > FOLD_ANGLE:
        frame, link = where
        raise ValueError(
            f"the backbone folds back on itself: at movement time t = "
            f"{frame / max(points.shape[0] - 1, 1):.2f} (0 start, 1 end) and arm index s = "
            f"{link / n_links:.2f} (0 base, 1 tip), its "
            f"direction turns {np.degrees(worst):.0f} deg within {FOLD_WINDOW:.0%} of the arm "
            f"length; at most {np.degrees(FOLD_ANGLE):.0f} deg allowed"
        )
    return points


# ----------------------------------------------------------------------------- pre-processing


def _arc_length_resample(frames: np.ndarray, n_s: int) -> np.ndarray:
    """Curves (T, N, 3) re-sampled at n_s points equally spaced in arc length (T, n_s, 3)."""
    chords = np.linalg.norm(np.diff(frames, axis=1), axis=-1)
    arc = np.concatenate([np.zeros((frames.shape[0], 1)), np.cumsum(chords, axis=1)], axis=1)
    if np.any(arc[:, -1] <= 0.0):
        frame = int(np.argmax(arc[:, -1] <= 0.0))
        raise ValueError(f"points[{frame}] has zero arc length; every frame must span a curve")
    s_new = np.linspace(0.0, 1.0, n_s)
    out = np.empty((frames.shape[0], n_s, 3))
    for k, (s_old, curve) in enumerate(zip(arc / arc[:, -1:], frames, strict=True)):
        for axis in range(3):
            out[k, :, axis] = np.interp(s_new, s_old, curve[:, axis])
    return out


def _check_count(name: str, value, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")


def resample(points, n_s: int = 50, n_t: int = 50) -> np.ndarray:
    """Resample ``points`` (T, N, 3) to (n_t, n_s, 3), uniform in arc length s and time t.

    Each frame is re-parametrised by its normalised cumulative chord length
    ``s in [0, 1]`` and linearly interpolated at ``n_s`` equally spaced s; then every
    arm index is linearly interpolated at ``n_t`` equally spaced ``t in [0, 1]`` (the
    input frames are taken as equally spaced in time). No smoothing.
    """
    points = validate_points(points, min_frames=MIN_FRAMES, min_points=MIN_POINTS)
    _check_count("n_s", n_s, 2)
    _check_count("n_t", n_t, 2)
    in_space = _arc_length_resample(points, n_s)
    t_old, t_new = np.linspace(0.0, 1.0, points.shape[0]), np.linspace(0.0, 1.0, n_t)
    flat = in_space.reshape(points.shape[0], -1)
    out = np.stack([np.interp(t_new, t_old, column) for column in flat.T], axis=-1)
    return out.reshape(n_t, n_s, 3)


def smooth_surface(values, degree: int = 7, *, shape: tuple[int, int] | None = None) -> np.ndarray:
    """Least-squares 2-D polynomial fit of ``values`` (n_t, n_s, ...) sampled uniformly on [0, 1]^2.

    Tensor-product Legendre basis ``P_a(2t - 1) P_b(2s - 1)``, ``a, b <= degree`` (the
    paper's 7-degree surface fit; Legendre for conditioning), one fit per trailing
    channel. Returns the fit evaluated on a uniform grid of ``shape`` = (n_t', n_s')
    (default: the input grid), i.e. (n_t', n_s', ...).
    """
    values = np.asarray(values, dtype=float)
    if values.ndim < 2:
        raise ValueError(f"values must have shape (n_t, n_s, ...), got {values.shape}")
    _check_count("degree", degree, 0)
    _check_finite_values(values)
    n_t, n_s = values.shape[:2]
    if min(n_t, n_s) <= degree:
        raise ValueError(
            f"a degree-{degree} fit needs more than {degree} samples in t and s, got {n_t} x {n_s}"
        )
    out_t, out_s = (n_t, n_s) if shape is None else shape
    _check_count("shape[0]", out_t, 1)
    _check_count("shape[1]", out_s, 1)

    def basis(rows: int, cols: int) -> np.ndarray:
        t_grid, s_grid = np.meshgrid(
            np.linspace(-1, 1, rows), np.linspace(-1, 1, cols), indexing="ij"
        )
        return legendre.legvander2d(t_grid.ravel(), s_grid.ravel(), [degree, degree])

    targets = values.reshape(n_t * n_s, -1)
    coefficients, *_ = np.linalg.lstsq(basis(n_t, n_s), targets, rcond=None)
    return (basis(out_t, out_s) @ coefficients).reshape((out_t, out_s) + values.shape[2:])


def _check_finite_values(values: np.ndarray) -> None:
    if not np.all(np.isfinite(values)):
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(values))[0])
        raise ValueError(f"values{list(index)} = {values[index]} is not finite")


def preprocess(
    points,
    *,
    n_s: int = 50,
    n_t: int = 50,
    degree: int | None = 7,
    robot_length: float | None = None,
) -> np.ndarray:
    """The paper's pre-processing of a raw recording (T, N, 3) -> (n_t, n_s, 3).

    1. translate every frame so that its base point is at the origin;
    2. smooth and resample: the Cartesian coordinates x, y, z are fitted as surfaces
       over (time, raw point index) by ``smooth_surface`` of degree ``degree``, the fit
       is evaluated at ``n_t`` times on a fine index grid, and each frame is re-sampled
       at ``n_s`` points equally spaced in arc length; the base is translated to the
       origin again (the fit does not pin it). ``degree=None`` skips the fit
       (``resample``: linear interpolation only).
    3. rescale globally (one factor for all frames, so elongation is preserved): the arm
       length at t = 0 becomes ``robot_length`` (m; None keeps the recording's units).
       The experiment's choice, 0.118 m, and why: ``stiffflop_learning.experiment.config``.

    Why the Cartesian points are fitted, not the angle/offset surfaces: the paper
    smooths the raw noisy positions, and the Euler angles are differences of tangents,
    so computed from noisy points they carry noise ~ noise_std / Delta L (~0.25 rad per
    link for 1 mm on 4 mm links) that a surface fit cannot undo once the minimal-twist
    frames have absorbed it, and errors in fitted angles integrate along the chain. On
    the default reach with 1 mm noise, fitting the angle surfaces gave ~7x the position
    error of the raw resampled data, fitting the points ~0.2x. Fitting before the
    arc-length resampling keeps the noise out of the arc length (noise lengthens a
    polyline), hence the order. The Euler/offset surfaces are computed from the
    returned points with ``to_surfaces``.

    Grid: ``t = linspace(0, 1, n_t)``, ``s = linspace(0, 1, n_s)``.
    """
    points = validate_points(points, min_frames=MIN_FRAMES, min_points=MIN_POINTS)
    _check_count("n_s", n_s, 2)
    _check_count("n_t", n_t, 2)
    if robot_length is not None and (not np.isfinite(robot_length) or robot_length <= 0.0):
        raise ValueError(f"robot_length must be finite and > 0 m (or None), got {robot_length}")
    points = points - points[:, :1]
    if degree is None:
        grid = resample(points, n_s=n_s, n_t=n_t)
    else:
        _check_count("degree", degree, 0)
        if min(points.shape[:2]) <= degree:
            raise ValueError(
                f"a degree-{degree} fit needs more than {degree} frames and points, got "
                f"{points.shape[0]} frames x {points.shape[1]} points"
            )
        fine = max(4 * points.shape[1], 4 * n_s)  # index grid fine enough for the arc length
        grid = _arc_length_resample(smooth_surface(points, degree, shape=(n_t, fine)), n_s)
        grid = grid - grid[:, :1]
    if robot_length is None:
        return grid
    initial_length = np.sum(np.linalg.norm(np.diff(grid[0], axis=0), axis=-1))
    return grid * (robot_length / initial_length)

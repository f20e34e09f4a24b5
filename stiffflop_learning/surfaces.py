"""Spatiotemporal representation of a continuum arm: Euler-angle and offset surfaces.

Implements the section "Spatiotemporal representation of octopus movements" of
Malekzadeh, Calinon et al. (2014): the arm is a kinematic chain of revolute joints
(three ZYX Euler angles) alternated with prismatic joints (a scalar offset along the
local z axis). Pure numpy; vectorised over time.

Notation

- ``points`` (T, N, 3): backbone points ``p_0 .. p_(N-1)`` of T frames, ``p_0`` the
  base. There are ``n = N - 1`` links; link j joins ``p_j`` to ``p_(j+1)``.
- ``angles`` (T, n, 3): ``[theta_z, theta_y, theta_x]`` of each link's joint, *relative*
  to the previous link, ``Rrel_j = Rz(theta_z) Ry(theta_y) Rx(theta_x)`` (ZYX order).
- ``offsets`` (T, n): ``Delta L_j`` (m), the length of link j.
- ``frames`` (T, n, 3, 3): ``R_j = R_(j-1) Rrel_j`` with ``R_(-1) = I`` (the base frame);
  the z axis of ``R_j`` is the unit tangent of link j, so
  ``p_(j+1) = p_j + R_j e3 Delta L_j``. Zero angles give a straight arm along +z, the
  robot's rest pose, so the robot's retargeting formulas apply as written.

The arm-index ``s`` of point j is ``j / n`` and the time index of frame k is
``k / (T - 1)``: both lie in [0, 1] (paper: s = 0 base, s = 1 tip).

Choice of the Euler angles (``to_surfaces``). A point curve fixes only the tangent of
each link (2 DoF), while ``Rrel_j`` has 3. The twist about the tangent is fixed to the
minimal one: ``Rrel_j`` is the smallest rotation taking e3 to the new tangent expressed
in the previous frame, ``v = R_(j-1)^T t_j``, i.e. ``Rrel_j = Rz(a) Ry(b) Rz(-a)`` with
``a = atan2(v_y, v_x)``, ``b = atan2(hypot(v_x, v_y), v_z)`` (the robot's own module
rotation ``R_(i-1)i``). The resulting frames are a discrete parallel-transport (Bishop)
frame: no twist is invented, and ``theta_z`` is only the second-order coupling of the
two bends (about ``theta_x theta_y / 2`` per link). Degenerate cases:

- a zero-length link (``Delta L_j = 0``) has no tangent: it keeps the previous frame
  (``Rrel_j = I``), which ``from_surfaces`` reproduces exactly;
- an exactly reversed tangent (``v = -e3``, a 180 degree fold in one link) has no
  unique minimal rotation: ``Ry(pi)`` (``a = 0``) is used;
- ZYX gimbal lock (``|theta_y| = pi/2``, a single link turning 90 degrees towards its
  local x) is resolved with ``theta_x = 0``.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "euler_zyx_to_matrix",
    "frames_from_surfaces",
    "from_surfaces",
    "matrix_to_euler_zyx",
    "minimal_rotation",
    "to_surfaces",
    "validate_points",
    "validate_surfaces",
]

_GIMBAL_EPS = 1e-12  # cos(theta_y) below which the ZYX decomposition is in gimbal lock
_ZERO_LINK = 1e-14  # relative link length (to the arm size) treated as a zero-length link


# ----------------------------------------------------------------------------- validation


def validate_points(points, *, name: str = "points", min_frames: int = 1, min_points: int = 2):
    """``points`` as a finite float array (T, N, 3) with T >= min_frames, N >= min_points."""
    array = np.asarray(points, dtype=float)
    if array.ndim != 3 or array.shape[-1] != 3:
        raise ValueError(
            f"{name} must have shape (T, N, 3) (frames, points, xyz), got {array.shape}"
        )
    frames, n_points = array.shape[:2]
    if frames < min_frames:
        raise ValueError(f"{name} has {frames} frame(s); at least {min_frames} are required")
    if n_points < min_points:
        raise ValueError(
            f"{name} has {n_points} point(s) per frame; at least {min_points} are required"
        )
    _check_finite(array, name)
    return array


def _check_finite(array: np.ndarray, name: str) -> None:
    if not np.all(np.isfinite(array)):
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
        raise ValueError(
            f"{name}{list(index)} = {array[index]} is not finite; all values must be finite"
        )


def _validate_angles(angles) -> np.ndarray:
    array = np.asarray(angles, dtype=float)
    if array.ndim != 3 or array.shape[-1] != 3 or array.shape[1] < 1:
        raise ValueError(
            "angles must have shape (T, n, 3) [theta_z, theta_y, theta_x] with n >= 1 links, "
            f"got {array.shape}"
        )
    _check_finite(array, "angles")
    return array


def validate_surfaces(angles, offsets) -> tuple[np.ndarray, np.ndarray]:
    """``angles`` (T, n, 3) and ``offsets`` (T, n) as finite float arrays of matching shape."""
    angles = _validate_angles(angles)
    offsets = np.asarray(offsets, dtype=float)
    if offsets.shape != angles.shape[:2]:
        raise ValueError(
            f"offsets must have shape (T, n) = {angles.shape[:2]} to match angles "
            f"{angles.shape}, got {offsets.shape}"
        )
    _check_finite(offsets, "offsets")
    return angles, offsets


# ----------------------------------------------------------------------------- rotations


def euler_zyx_to_matrix(angles, *, half_tangent: bool = False) -> np.ndarray:
    """``Rz(theta_z) Ry(theta_y) Rx(theta_x)`` (..., 3, 3) of angles (..., 3), ZYX order.

    ``half_tangent=True`` takes cos and sin from u = tan(theta / 2), cos = (1 - u^2) / (1 + u^2),
    sin = 2 u / (1 + u^2): one tan instead of a cos and a sin (numpy vectorises float64 tan
    but not cos and sin: 13 us against 74 us for 7,500 angles here), the same matrices to
    round-off (a few 1e-16); the default keeps the bits that ``to_surfaces`` was built with.
    """
    angles = np.asarray(angles, dtype=float)
    by_axis = np.ascontiguousarray(np.moveaxis(angles, -1, 0))  # (3, ...): contiguous rows
    if half_tangent:
        u = np.tan(0.5 * by_axis)
        u_sq = u * u
        scale = 1.0 / (1.0 + u_sq)
        (cz, cy, cx), (sz, sy, sx) = (1.0 - u_sq) * scale, 2.0 * u * scale
    else:
        (cz, cy, cx), (sz, sy, sx) = np.cos(by_axis), np.sin(by_axis)
    out = np.empty(angles.shape[:-1] + (3, 3))
    out[..., 0, 0] = cz * cy
    out[..., 0, 1] = cz * sy * sx - sz * cx
    out[..., 0, 2] = cz * sy * cx + sz * sx
    out[..., 1, 0] = sz * cy
    out[..., 1, 1] = sz * sy * sx + cz * cx
    out[..., 1, 2] = sz * sy * cx - cz * sx
    out[..., 2, 0] = -sy
    out[..., 2, 1] = cy * sx
    out[..., 2, 2] = cy * cx
    return out


def matrix_to_euler_zyx(rotation) -> np.ndarray:
    """``[theta_z, theta_y, theta_x]`` (..., 3) with ``Rz Ry Rx = rotation`` (..., 3, 3).

    ``theta_y`` in [-pi/2, pi/2]; in gimbal lock (``cos theta_y = 0``) ``theta_x = 0``.
    """
    rotation = np.asarray(rotation, dtype=float)
    cos_y = np.hypot(rotation[..., 0, 0], rotation[..., 1, 0])
    theta_y = np.arctan2(-rotation[..., 2, 0], cos_y)  # R31 = -sin(theta_y)
    locked = cos_y < _GIMBAL_EPS
    theta_z = np.where(
        locked,
        np.arctan2(-rotation[..., 0, 1], rotation[..., 1, 1]),
        np.arctan2(rotation[..., 1, 0], rotation[..., 0, 0]),  # R21 / R11 = tan(theta_z)
    )
    theta_x = np.where(
        locked, 0.0, np.arctan2(rotation[..., 2, 1], rotation[..., 2, 2])
    )  # R32 / R33 = tan(theta_x)
    return np.stack([theta_z, theta_y, theta_x], axis=-1)


def minimal_rotation(direction) -> np.ndarray:
    """Smallest rotation (..., 3, 3) taking e3 to the unit vectors ``direction`` (..., 3).

    ``Rz(a) Ry(b) Rz(-a)`` with ``v = [sin b cos a, sin b sin a, cos b]``, written in
    ``v`` directly; ``Ry(pi)`` for ``v = -e3``.
    """
    v = np.asarray(direction, dtype=float)
    vx, vy, vz = v[..., 0], v[..., 1], v[..., 2]
    radial2 = vx * vx + vy * vy
    # (1 - cos b) / sin^2 b = 1 / (1 + v_z); the second form is exact near v_z = -1.
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = np.where(vz >= 0.0, 1.0 / (1.0 + vz), (1.0 - vz) / radial2)
    reversed_ = (vz < 0.0) & (radial2 == 0.0)
    factor = np.where(reversed_, 0.0, factor)
    rows = [
        [1.0 - factor * vx * vx, -factor * vx * vy, vx],
        [-factor * vx * vy, 1.0 - factor * vy * vy, vy],
        [-vx, -vy, vz],
    ]
    matrix = np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)
    return np.where(reversed_[..., None, None], np.diag([-1.0, 1.0, -1.0]), matrix)


# ----------------------------------------------------------------------------- surfaces


def to_surfaces(points) -> tuple[np.ndarray, np.ndarray]:
    """Euler-angle and offset surfaces of backbone curves ``points`` (T, N, 3), N >= 2.

    Returns ``angles`` (T, N-1, 3) as ``[theta_z, theta_y, theta_x]`` (rad) and
    ``offsets`` (T, N-1) (``Delta L``, units of ``points``). The base ``p_0`` is taken as
    the origin (the representation is translation-free). See the module docstring for
    the minimal-twist choice and the degenerate cases.
    """
    points = validate_points(points)
    links = np.diff(points, axis=1)  # p_(j+1) - p_j, (T, n, 3)
    offsets = np.linalg.norm(links, axis=-1)  # Delta L_j
    scale = max(float(np.max(offsets)), np.finfo(float).tiny)
    zero = offsets <= _ZERO_LINK * scale
    with np.errstate(divide="ignore", invalid="ignore"):
        tangents = np.where(zero[..., None], 0.0, links / offsets[..., None])

    n_frames, n_links = offsets.shape
    angles = np.empty((n_frames, n_links, 3))
    frame = np.broadcast_to(np.eye(3), (n_frames, 3, 3))  # R_(-1) = I, the base frame
    for j in range(n_links):
        local = np.einsum("tji,tj->ti", frame, tangents[:, j])  # v = R_(j-1)^T t_j
        rel = minimal_rotation(local)
        rel = np.where(zero[:, j, None, None], np.eye(3), rel)  # no tangent: keep the frame
        angles[:, j] = matrix_to_euler_zyx(rel)
        # Recompose from the angles (not ``rel``) so from_surfaces follows the same path.
        frame = frame @ euler_zyx_to_matrix(angles[:, j])  # R_j = R_(j-1) Rrel_j
    return angles, offsets


def frames_from_surfaces(angles) -> np.ndarray:
    """Link frames ``R_j = R_(j-1) Rz Ry Rx`` (T, n, 3, 3) of angles (T, n, 3), ``R_(-1) = I``."""
    angles = _validate_angles(angles)
    relative = euler_zyx_to_matrix(angles)  # Rrel_j, (T, n, 3, 3)
    frames = np.empty_like(relative)
    frame = np.broadcast_to(np.eye(3), relative.shape[:1] + (3, 3))
    for j in range(angles.shape[1]):
        frame = frame @ relative[:, j]
        frames[:, j] = frame
    return frames


def from_surfaces(angles, offsets) -> np.ndarray:
    """Backbone points (T, n+1, 3) of ``angles`` (T, n, 3) and ``offsets`` (T, n); base at 0.

    ``p_(j+1) = p_j + R_j e3 Delta L_j`` with ``R_j`` from ``frames_from_surfaces``.
    """
    angles, offsets = validate_surfaces(angles, offsets)
    tangents = frames_from_surfaces(angles)[..., :, 2]  # R_j e3, (T, n, 3)
    steps = tangents * offsets[..., None]
    base = np.zeros(offsets.shape[:1] + (1, 3))
    return np.concatenate([base, np.cumsum(steps, axis=1)], axis=1)

"""Retargeting a continuum-arm movement to a robot of K constant-curvature modules.

Implements "Imitation of octopus motion by the STIFF-FLOP robot" of Malekzadeh,
Calinon et al. (2014). The n links of the arm (``stiffflop_learning.surfaces``) are split into K
groups of equal size (link boundaries ``b_k = round(k n / K)``); module k is approximated
from the frames at its base and tip,

    Rrel = F_(k-1)^T F_k,
    alpha = atan(R23 / R13),   beta = arccos(R33),   L = sum of Delta L over its links,

(1-based matrix indices as in the paper). For K = 2 the paper's ``R_1, R_(n/2), R_n``
are ``F_0, F_1, F_2``.

Boundary frames ``F_k`` (the choice the retargeting tests pin down)

- ``F_0 = I``: the frame *before* the first joint, i.e. the fixed base frame of the
  robot. The first link's joint rotation (the orientation of the arm at its base) is
  part of module 1's bend, as it must be for a robot whose base cannot turn; the frame
  after the first joint would silently drop it.
- ``F_k = R_(b_k - 1) H_k`` for ``k >= 1``: the frame of the module's last link advanced
  by ``H_k``, half of that link's own joint rotation (same axis, half the angle). A link
  is a chord, and the chord of a constant-curvature arc is parallel to the tangent at
  its mid-point, so the tangent at the module's tip lies half a link angle beyond it.
  Without this step beta is biased by half a link angle (0.01 rad for 100 links per
  module at beta = 2 rad); with it a finely sampled constant-curvature chain is
  recovered to second order.

Computed without the link frames themselves: with ``S_k`` the product of module k's link
rotations, ``F_k = S_1 ... S_k H_k``, so ``Rrel = H_(k-1)^T S_k H_k`` (``H_0 = I``); the
same matrix to round-off, at the cost of one batched product per link.

``beta`` is evaluated as ``atan2(hypot(R13, R23), R33)``, equal to ``arccos(R33)`` on a
rotation matrix and exact for small beta. ``alpha`` is unwrapped over time
(``numpy.unwrap`` along T) so module trajectories are continuous; it is meaningless
where beta is ~0 and jumps there before unwrapping. ``L`` is the paper's sum of link
lengths (chords), shorter than the arc by ~``theta^2 / 24`` relative, theta the angle
per link.
"""

from __future__ import annotations

import numpy as np

from stiffflop_learning.surfaces import euler_zyx_to_matrix, validate_surfaces

__all__ = [
    "module_boundaries",
    "to_modules",
    "to_modules_stack",
    "to_modules_with_report",
]


def module_boundaries(n_links: int, n_modules: int) -> np.ndarray:
    """Link boundaries ``b_0 = 0 < b_1 < ... < b_K = n`` (K+1,) of K near-equal groups."""
    if isinstance(n_modules, bool) or not isinstance(n_modules, int | np.integer) or n_modules < 1:
        raise ValueError(f"n_modules must be an integer >= 1, got {n_modules!r}")
    if n_links < n_modules:
        raise ValueError(f"{n_links} link(s) cannot be split into n_modules={n_modules} modules")
    return np.round(np.arange(n_modules + 1) * n_links / n_modules).astype(int)


def _segment_products(relative: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """S_k = Rrel_(b_(k-1)) ... Rrel_(b_k - 1) (..., T, K, 3, 3): each module's link rotations.

    The K products run side by side, left to right, shorter segments padded with the
    identity (exact in floating point), so a module costs one batched product per link;
    leading dims ``...`` (a stack of movements) ride along in the same products.
    """
    n_modules = bounds.size - 1
    lengths = np.diff(bounds)
    lead = relative.shape[:-3]
    # link axis first: every factor of the products below is one contiguous block
    padded = np.empty((int(lengths.max()),) + lead + (n_modules, 3, 3))
    padded[...] = np.eye(3)
    for k in range(n_modules):
        links = relative[..., bounds[k] : bounds[k + 1], :, :]
        padded[: lengths[k], ..., k, :, :] = np.moveaxis(links, -3, 0)
    product = padded[0]
    for step in range(1, padded.shape[0]):
        product = product @ padded[step]
    return product


def _half_rotation(angles: np.ndarray) -> np.ndarray:
    """Half of each joint rotation Rz Ry Rx of ``angles`` (..., 3): same axis, half the angle.

    From the joint's unit quaternion q = (w, v) = qz(theta_z) qy(theta_y) qx(theta_x), sign
    chosen so w >= 0 (the rotation angle phi in [0, pi]): the half rotation is
    (1 + w, v) / sqrt(2 (1 + w)) = (cos(phi/4), sin(phi/4) axis), written out as a matrix
    (with f = 1 / (1 + w), entry 01 is f v_x v_y - v_z, and so on).
    """
    half = 0.5 * angles
    cz, sz = np.cos(half[..., 0]), np.sin(half[..., 0])
    cy, sy = np.cos(half[..., 1]), np.sin(half[..., 1])
    cx, sx = np.cos(half[..., 2]), np.sin(half[..., 2])
    w = cz * cy * cx + sz * sy * sx
    x = cz * cy * sx - sz * sy * cx
    y = cz * sy * cx + sz * cy * sx
    z = sz * cy * cx - cz * sy * sx
    sign = np.where(w < 0.0, -1.0, 1.0)  # q and -q are the same rotation
    w, x, y, z = sign * w, sign * x, sign * y, sign * z
    f = 1.0 / (1.0 + w)
    out = np.empty(angles.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1.0 - f * (y * y + z * z)
    out[..., 0, 1] = f * x * y - z
    out[..., 0, 2] = f * x * z + y
    out[..., 1, 0] = f * x * y + z
    out[..., 1, 1] = 1.0 - f * (x * x + z * z)
    out[..., 1, 2] = f * y * z - x
    out[..., 2, 0] = f * x * z - y
    out[..., 2, 1] = f * y * z + x
    out[..., 2, 2] = 1.0 - f * (x * x + y * y)
    return out


def _clip_limits(clip, rest_length, max_elongation, max_beta) -> tuple | None:
    """None without ``clip``, else the checked (rest_length, max_elongation, max_beta)."""
    if not clip:
        return None
    if rest_length is None or not np.isfinite(rest_length) or rest_length <= 0.0:
        raise ValueError(f"clip=True needs rest_length > 0 m (L0), got {rest_length}")
    if max_elongation is None or max_beta is None:
        raise ValueError(
            "clip=True needs the robot's max_elongation and max_beta "
            "(stiffflop_sim.params.ModuleParams)"
        )
    if not np.isfinite(max_elongation) or max_elongation < 0.0:
        raise ValueError(f"max_elongation must be finite and >= 0, got {max_elongation}")
    if not np.isfinite(max_beta) or not 0.0 < max_beta <= np.pi:
        raise ValueError(f"max_beta must lie in (0, pi] rad, got {max_beta}")
    return rest_length, max_elongation, max_beta


def _rotate_e3_through_modules(angles, bounds, half) -> np.ndarray:
    """Rrel_k e3 = H_(k-1)^T S_k H_k e3 (..., T, K, 3) without forming S_k: H_k e3 rotated by
    module k's link rotations from its last link to its first, each Rz Ry Rx applied as three
    plane rotations (cos and sin from one tan of the half angle, as ``euler_zyx_to_matrix``
    with ``half_tangent``).  The matrix products' column 3 to round-off, at a third of their
    cost: a stack's retargeting (``to_modules_stack``)."""
    lengths = np.diff(bounds)
    steps = np.arange(int(lengths.max()))
    pad = steps[None, :] >= lengths[:, None]  # (K, m): identity links after a short module
    links = np.where(pad, 0, bounds[:-1, None] + steps[None, :])
    by_link = np.ascontiguousarray(np.moveaxis(angles, (-2, -1), (0, 1)))  # (n, 3, ..., T)
    gathered = by_link[links]  # (K, m, 3, ..., T), contiguous
    gathered[pad] = 0.0
    u = np.tan(0.5 * gathered)
    u_sq = u * u
    scale = 1.0 / (1.0 + u_sq)
    cos, sin = (1.0 - u_sq) * scale, 2.0 * u * scale  # angle rows theta_z, theta_y, theta_x
    v0, v1, v2 = (np.moveaxis(half[..., i, 2], -1, 0) for i in range(3))  # H_k e3, (K, ..., T)
    for j in reversed(range(steps.size)):
        (cz, cy, cx), (sz, sy, sx) = np.moveaxis(cos[:, j], 1, 0), np.moveaxis(sin[:, j], 1, 0)
        v1, v2 = cx * v1 - sx * v2, sx * v1 + cx * v2  # Rx
        v0, v2 = cy * v0 + sy * v2, cy * v2 - sy * v0  # Ry
        v0, v1 = cz * v0 - sz * v1, sz * v0 + cz * v1  # Rz
    out = np.moveaxis(np.stack([v0, v1, v2], axis=-1), 0, -2)  # (..., T, K, 3)
    prev = half[..., :-1, :, :]  # H_(k-1) for k >= 2: out_k <- H_(k-1)^T out_k
    out[..., 1:, :] = np.einsum("...ji,...j->...i", prev, out[..., 1:, :])
    return out


def _modules(angles, offsets, bounds, limits, *, by_vectors=False) -> tuple[np.ndarray, int]:
    """cc (..., T, K, 3) of validated surfaces (..., T, n, 3), (..., T, n); ``limits``:
    None or (rest_length, max_elongation, max_beta) to clip to.  Leading dims ``...`` are
    independent movements (alpha is unwrapped along each one's T).  ``by_vectors``: the
    module tangents by ``_rotate_e3_through_modules`` (the same to round-off)."""
    half = _half_rotation(angles[..., bounds[1:] - 1, :])  # H_k of each module's last link
    if by_vectors:
        r13, r23, r33 = np.moveaxis(_rotate_e3_through_modules(angles, bounds, half), -1, 0)
    else:
        relative = euler_zyx_to_matrix(angles, half_tangent=True)  # Rrel_j, (..., T, n, 3, 3)
        segments = _segment_products(relative, bounds)  # S_k, (..., T, K, 3, 3)
        # F_k = S_1 ... S_k H_k, F_0 = I, so F_(k-1)^T F_k = H_(k-1)^T S_k H_k (H_0 = I)
        rel = segments @ half
        rel[..., 1:, :, :] = np.swapaxes(half[..., :-1, :, :], -1, -2) @ rel[..., 1:, :, :]
        r13, r23, r33 = rel[..., 0, 2], rel[..., 1, 2], rel[..., 2, 2]
    alpha = np.unwrap(np.arctan2(r23, r13), axis=-2)  # alpha = atan(R23 / R13), along T
    beta = np.arctan2(np.hypot(r13, r23), r33)  # beta = arccos(R33)
    length = np.add.reduceat(offsets, bounds[:-1], axis=-1)  # L = sum Delta L
    n_clipped = 0
    if limits is not None:
        rest_length, max_elongation, max_beta = limits
        # hard limits L0 <= L <= (1 + 0.8) L0 and beta <= 2 pi / 3
        clipped_length = np.clip(length, rest_length, (1.0 + max_elongation) * rest_length)
        clipped_beta = np.minimum(beta, max_beta)
        n_clipped = int(np.count_nonzero(clipped_length != length))
        n_clipped += int(np.count_nonzero(clipped_beta != beta))
        length, beta = clipped_length, clipped_beta
    return np.stack([length, alpha, beta], axis=-1), n_clipped


def to_modules_with_report(
    angles,
    offsets,
    n_modules: int = 2,
    *,
    rest_length: float | None = None,
    max_elongation: float | None = None,
    max_beta: float | None = None,
    clip: bool = False,
) -> tuple[np.ndarray, int]:
    """``to_modules`` that also returns how many L or beta entries were clipped."""
    angles, offsets = validate_surfaces(angles, offsets)
    bounds = module_boundaries(offsets.shape[1], n_modules)
    limits = _clip_limits(clip, rest_length, max_elongation, max_beta)
    return _modules(angles, offsets, bounds, limits)


def to_modules_stack(angles, offsets, n_modules: int = 2, **limits) -> np.ndarray:
    """``to_modules`` of B movements at once: angles (B, T, n, 3), offsets (B, T, n) ->
    cc (B, T, K, 3), entry b that of ``to_modules(angles[b], offsets[b], n_modules,
    **limits)`` (batched, the module tangents by ``_rotate_e3_through_modules``; equal to
    round-off)."""
    angles, offsets = np.asarray(angles, dtype=float), np.asarray(offsets, dtype=float)
    if angles.ndim != 4 or offsets.shape != angles.shape[:3]:
        raise ValueError(
            f"angles must be (B, T, n, 3) and offsets (B, T, n); got {angles.shape}, "
            f"{offsets.shape}"
        )
    flat = angles.reshape((-1,) + angles.shape[2:]), offsets.reshape(-1, offsets.shape[2])
    validate_surfaces(*flat)
    bounds = module_boundaries(offsets.shape[2], n_modules)
    options = {"clip": False, "rest_length": None, "max_elongation": None, "max_beta": None}
    unknown = set(limits) - set(options)
    if unknown:
        raise TypeError(f"to_modules_stack got unexpected keywords {sorted(unknown)}")
    options.update(limits)
    clip_limits = _clip_limits(**options)
    return _modules(angles, offsets, bounds, clip_limits, by_vectors=True)[0]


def to_modules(
    angles,
    offsets,
    n_modules: int = 2,
    *,
    rest_length: float | None = None,
    max_elongation: float | None = None,
    max_beta: float | None = None,
    clip: bool = False,
) -> np.ndarray:
    """Module variables ``cc`` (T, K, 3), rows ``[L, alpha, beta]``, of an arm's surfaces.

    ``angles`` (T, n, 3) ``[theta_z, theta_y, theta_x]`` and ``offsets`` (T, n) as from
    ``stiffflop_learning.surfaces.to_surfaces``; K = ``n_modules`` <= n. With ``clip=True`` the
    robot's hard limits ``L0 <= L <= (1 + max_elongation) L0`` and ``beta <= max_beta``
    are applied (``rest_length`` = L0 in m, ``max_elongation`` and ``max_beta`` are then
    required: the numerical core states no robot limits of its own; the experiment passes
    those of ``stiffflop_sim.params``). See the module docstring.
    """
    cc, _ = to_modules_with_report(
        angles,
        offsets,
        n_modules,
        rest_length=rest_length,
        max_elongation=max_elongation,
        max_beta=max_beta,
        clip=clip,
    )
    return cc

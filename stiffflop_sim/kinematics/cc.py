"""Constant-curvature kinematics of the STIFF-FLOP robot (pure numpy).

Implements the section "STIFF-FLOP robot kinematics" of Malekzadeh, Calinon et al.
(2014). Every function is vectorised over arbitrary leading dimensions ``...``
(time, batch, ...); nothing here imports mujoco.

Notation (one module i; the index i is dropped inside a module)

- ``cc = [L, alpha, beta]``: constant-curvature coordinates of a module, a row of
  length 3. ``L`` arc length (m); ``alpha`` direction of the bending plane (rad),
  measured from the base frame x axis about z; ``beta`` total bending angle (rad),
  ``beta >= 0``. A chain of K modules is ``cc`` of shape ``(..., K, 3)``.
- ``rho = L / beta``: curvature radius (m); infinite for a straight module. It is
  never formed explicitly: every formula is rewritten in ``L`` with the even, smooth
  functions ``sin(b)/b`` and ``(1 - cos b)/b = 2 sin^2(b/2)/b`` so ``beta = 0`` is
  exact (``Q -> [0, 0, L]``), warning-free and has continuous derivatives.
- At rest the module lies along ``e3`` (+z) of its base frame.
- ``Q`` (3,): tip position in the module base frame,
  ``Q = [rho (1 - cos beta) cos alpha, rho (1 - cos beta) sin alpha, rho sin beta]``.
- ``gamma`` in [0, 1]: fractional arc position along a module (0 base, 1 tip), eq. 6
  ``F(gamma) = Q`` with ``beta -> beta gamma`` (``rho`` fixed).
- ``R_(i-1)i`` (3, 3): orientation of the tip frame of module i in the tip frame of
  module i-1 (the paper's matrix in terms of ``Q``); it equals
  ``Rz(alpha) Ry(beta) Rz(-alpha)``, which maps e3 to the tip tangent.
- Chain: ``y = sum_i R_0(i-1) Q_i``, ``R_0K = prod_i R_(i-1)i``, ``R_00 = I``.
- Bending vector ``v = [L, bx, by] = [L, beta cos alpha, beta sin alpha]``: the
  singularity-free module coordinates the controller feeds back on.

Paper formula -> function

- ``Q`` of (L, alpha, beta) .................. ``module_tip``
- eq. 6, ``F(gamma)`` ......................... ``module_point``, ``backbone``
- ``R_(i-1)i`` ................................ ``module_rotation``
- inverse relations (rho, alpha, beta of Q) ... ``module_from_tip``
- ``y``, ``R_0K`` recursion ................... ``tip_pose``, ``module_frames``
- retargeting ``alpha = atan(R23/R13)``,
  ``beta = arccos(R33)`` ...................... ``cc_from_rotation``
- ``L0 < L < L0 + 0.8 L0`` limits ............. ``check_cc``, ``clip_cc``
"""

from __future__ import annotations

import numpy as np

from stiffflop_sim.errors import UserInputError
from stiffflop_sim.kinematics import chain
from stiffflop_sim.kinematics.limits import LIMIT_TOLERANCE as LIMIT_TOLERANCE
from stiffflop_sim.kinematics.limits import MAX_BETA as MAX_BETA
from stiffflop_sim.kinematics.limits import MAX_ELONGATION as MAX_ELONGATION
from stiffflop_sim.kinematics.limits import as_checked_array

__all__ = [
    "backbone",
    "bending_vector",
    "cc_from_bending_vector",
    "cc_from_rotation",
    "module_frames",
    "module_from_tip",
    "module_point",
    "module_rotation",
    "tip_jacobian",
    "tip_pose",
]

# ----------------------------------------------------------------------------- scalar helpers


def _sinc(b):
    """``sin(b) / b``, exactly 1 at ``b = 0``."""
    return np.sinc(b / np.pi)


# ----------------------------------------------------------------------------- single module
# Every pose below is evaluated in bending-vector form by ``kinematics.chain`` (its docstring
# gives the formulas): Q = L [f bx, f by, g] and R = I + g W + f W^2, which are the paper's
# Q and R_(i-1)i written without rho and without alpha.


def _tip(length, alpha, beta):
    """Q (..., 3) of broadcastable (L, alpha, beta) arrays."""
    bx, by = beta * np.cos(alpha), beta * np.sin(alpha)
    f, g = chain.module_terms(np.abs(beta))
    lf = length * f
    out = np.empty(np.broadcast_shapes(np.shape(length), np.shape(bx)) + (3,))
    out[..., 0] = lf * bx  # rho (1 - cos beta) cos alpha
    out[..., 1] = lf * by  # rho (1 - cos beta) sin alpha
    out[..., 2] = length * g  # rho sin beta
    return out


def module_tip(cc) -> np.ndarray:
    """Tip position ``Q`` (..., 3) of modules ``cc = [L, alpha, beta]`` (..., 3).

    ``Q = [rho (1 - cos beta) cos alpha, rho (1 - cos beta) sin alpha, rho sin beta]``,
    ``rho = L / beta``; ``Q = [0, 0, L]`` for ``beta = 0``.
    """
    cc = as_checked_array(cc, "cc", (3,))
    tips, _ = chain.poses_from_cc(cc[..., None, :])
    return np.ascontiguousarray(tips[:, 0].T).reshape(cc.shape)


def module_point(cc, gamma) -> np.ndarray:
    """Points ``F(gamma)`` (..., G, 3) along modules ``cc`` (..., 3), paper eq. 6.

    ``gamma`` (G,) in [0, 1] is the fractional arc position (0 base, 1 tip). With
    ``rho`` fixed, ``F(gamma)`` is ``Q`` of the sub-arc ``[gamma L, alpha, gamma beta]``.
    """
    cc = as_checked_array(cc, "cc", (3,))
    gamma = np.atleast_1d(np.asarray(gamma, dtype=float))
    if gamma.ndim != 1:
        raise UserInputError(f"gamma must have shape (G,), got {gamma.shape}")
    if not np.all(np.isfinite(gamma)) or np.any((gamma < 0.0) | (gamma > 1.0)):
        raise UserInputError(f"gamma must lie in [0, 1], got min {gamma.min()}, max {gamma.max()}")
    cc = cc[..., None, :]
    # F(gamma) = [rho (1 - cos(beta gamma)) cos alpha, ..., rho sin(beta gamma)]      (eq. 6)
    return _tip(gamma * cc[..., 0], cc[..., 1], gamma * cc[..., 2])


def module_rotation(cc) -> np.ndarray:
    """Tip orientation ``R_(i-1)i`` (..., 3, 3) of modules ``cc`` (..., 3) in their base frame.

    Closed form ``Rz(alpha) Ry(beta) Rz(-alpha)`` of the paper's matrix
    ``(1/Q'Q) [[-Q1^2+Q2^2+Q3^2, -2Q1Q2, 2Q1Q3], [-2Q1Q2, Q1^2-Q2^2+Q3^2, 2Q2Q3],
    [-2Q1Q3, -2Q2Q3, Q3^2-Q1^2-Q2^2]]``, which is undefined at ``Q = 0``; this form is
    exact at ``beta = 0`` (identity). It maps e3 to the tip tangent.
    """
    cc = as_checked_array(cc, "cc", (3,))
    _, rotations = chain.poses_from_cc(cc[..., None, :])
    return np.ascontiguousarray(rotations[:, :, 0].transpose(2, 0, 1)).reshape(cc.shape + (3,))


def module_from_tip(Q) -> np.ndarray:
    """Module coordinates ``[L, alpha, beta]`` (..., 3) of tip positions ``Q`` (..., 3).

    Paper's inverse relations ``rho = |Q|^2 / (2 r)``, ``alpha = atan(Q2/Q1)``,
    ``beta = arccos(1 - r/rho)``, ``L = rho beta`` with ``r = sqrt(Q1^2 + Q2^2)``,
    evaluated in the equivalent robust forms ``beta = 2 atan2(r, Q3)`` (the chord makes
    the angle beta/2 with e3) and ``L = |Q| / sinc(beta/2)`` (``|Q| = 2 rho sin(beta/2)``).
    These hold for beta in [0, 2 pi) and return ``[|Q|, 0, 0]`` for a straight module.
    """
    Q = as_checked_array(Q, "Q", (3,))
    radial = np.hypot(Q[..., 0], Q[..., 1])  # r = sqrt(Q1^2 + Q2^2)
    if np.any((radial == 0.0) & (Q[..., 2] < 0.0)):
        index = tuple(int(i) for i in np.argwhere((radial == 0.0) & (Q[..., 2] < 0.0))[0])
        raise UserInputError(
            f"Q{list(index)} = {Q[index].tolist()} lies on the negative z axis, which no "
            "constant-curvature module with beta < 2*pi reaches"
        )
    beta = 2.0 * np.arctan2(radial, Q[..., 2])  # = arccos(1 - r / rho)
    alpha = np.where(radial > 0.0, np.arctan2(Q[..., 1], Q[..., 0]), 0.0)  # atan(Q2 / Q1)
    length = np.linalg.norm(Q, axis=-1) / _sinc(0.5 * beta)  # L = rho beta
    return np.stack([length, alpha, beta], axis=-1)


def cc_from_rotation(R_rel, length) -> np.ndarray:
    """Module coordinates ``[L, alpha, beta]`` (..., 3) of relative tip rotations (..., 3, 3).

    Paper's retargeting: ``alpha = atan(R23 / R13)``, ``beta = arccos(R33)`` (1-based
    indices), ``L = length`` (broadcast to ``...``). beta is evaluated as
    ``atan2(hypot(R13, R23), R33)``, equal to ``arccos(clip(R33, -1, 1))`` for a rotation
    matrix but exact for small beta, where arccos loses half the digits. ``alpha = 0``
    where the module is straight.
    """
    R_rel = as_checked_array(R_rel, "R_rel", (3, 3))
    length = as_checked_array(length, "length", ())
    r13, r23, r33 = R_rel[..., 0, 2], R_rel[..., 1, 2], R_rel[..., 2, 2]
    sin_beta = np.hypot(r13, r23)
    alpha = np.where(sin_beta > 0.0, np.arctan2(r23, r13), 0.0)  # alpha = atan(R23 / R13)
    beta = np.arctan2(sin_beta, r33)  # beta = arccos(R33)
    length = np.broadcast_to(length, alpha.shape)
    return np.stack([length, alpha, beta], axis=-1)


# ----------------------------------------------------------------------------- bending vector


def bending_vector(cc) -> np.ndarray:
    """Bending vector ``[L, beta cos alpha, beta sin alpha]`` (..., 3) of ``cc`` (..., 3)."""
    return chain.bending_of(as_checked_array(cc, "cc", (3,)))


def cc_from_bending_vector(v) -> np.ndarray:
    """Module coordinates ``[L, alpha, beta]`` (..., 3) of bending vectors ``v`` (..., 3).

    ``beta = hypot(bx, by)``, ``alpha = atan2(by, bx)`` (0 where ``beta = 0``).
    """
    v = as_checked_array(v, "v", (3,))
    beta = np.hypot(v[..., 1], v[..., 2])
    alpha = np.where(beta > 0.0, np.arctan2(v[..., 2], v[..., 1]), 0.0)
    return np.stack([v[..., 0], alpha, beta], axis=-1)


# ----------------------------------------------------------------------------- chain


def _chain(cc):
    """Frame origins (..., K+1, 3) and rotations (..., K+1, 3, 3) of a validated chain."""
    positions, frames = chain.chain_frames(*chain.poses_from_cc(cc))
    lead, k = cc.shape[:-2], cc.shape[-2]
    positions = np.ascontiguousarray(positions.transpose(2, 1, 0)).reshape(lead + (k + 1, 3))
    frames = np.ascontiguousarray(frames.transpose(3, 2, 0, 1)).reshape(lead + (k + 1, 3, 3))
    return positions, frames


def module_frames(cc) -> tuple[np.ndarray, np.ndarray]:
    """Base frame then each module's tip frame of chains ``cc`` (..., K, 3).

    Returns positions (..., K+1, 3) and rotations (..., K+1, 3, 3) in the robot base
    frame; entry 0 is the base (origin, identity), entry i the tip of module i.
    """
    cc = as_checked_array(cc, "cc", (None, 3))
    return _chain(cc)


def tip_pose(cc) -> tuple[np.ndarray, np.ndarray]:
    """Robot tip position ``y`` (..., 3) and orientation ``R_0K`` (..., 3, 3).

    ``y = sum_i R_0(i-1) Q_i``, ``R_0K = prod_i R_(i-1)i``, ``R_00 = I``, for chains
    ``cc`` (..., K, 3) of K >= 1 modules, in the robot base frame.
    """
    cc = as_checked_array(cc, "cc", (None, 3))
    position, rotation = chain.chain_end(*chain.poses_from_cc(cc))
    lead = cc.shape[:-2]
    return (
        np.ascontiguousarray(position.T).reshape(lead + (3,)),
        np.ascontiguousarray(rotation.transpose(2, 0, 1)).reshape(lead + (3, 3)),
    )


def backbone(cc, points_per_module: int) -> np.ndarray:
    """Points (..., K * points_per_module + 1, 3) along chains ``cc`` (..., K, 3).

    Base point first, tip last; each module contributes ``points_per_module`` points at
    ``gamma = 1/P, 2/P, ..., 1`` (eq. 6) mapped by its base frame, so shared module
    endpoints appear once.
    """
    cc = as_checked_array(cc, "cc", (None, 3))
    if isinstance(points_per_module, bool) or not isinstance(points_per_module, int | np.integer):
        raise UserInputError(f"points_per_module must be an int, got {points_per_module!r}")
    if points_per_module < 1:
        raise UserInputError(f"points_per_module must be >= 1, got {points_per_module}")
    positions, rotations = _chain(cc)
    gamma = np.arange(1, points_per_module + 1) / points_per_module
    local = module_point(cc, gamma)  # F_i(gamma), (..., K, P, 3)
    # p_(i-1) + R_0(i-1) F_i(gamma)
    points = positions[..., :-1, None, :] + np.einsum(
        "...kij,...kpj->...kpi", rotations[..., :-1, :, :], local
    )
    points = points.reshape(cc.shape[:-2] + (-1, 3))
    return np.concatenate([positions[..., :1, :], points], axis=-2)


def tip_jacobian(cc) -> np.ndarray:
    """Jacobian (..., 3, 3K) of the tip position w.r.t. the modules' bending vectors.

    Columns are ordered ``[L1, bx1, by1, L2, bx2, by2, ...]`` with
    ``[L, bx, by] = [L, beta cos alpha, beta sin alpha]``; analytic and smooth at
    ``beta = 0``. For module j, ``dy/dv_j = R_0(j-1) (dQ_j/dv_j + dR_(j-1)j/dv_j w_j)``
    with ``w_j = R_0j^T (y - p_j)`` the rest of the chain seen from the tip of module j.
    """
    cc = as_checked_array(cc, "cc", (None, 3))
    length, bx, by, beta = chain.from_cc(cc)
    _, jac = chain.tip_and_jacobian(np.stack([length, bx, by]), beta)  # (3, 3, K, N)
    k = cc.shape[-2]
    return np.ascontiguousarray(jac.transpose(3, 0, 2, 1)).reshape(cc.shape[:-2] + (3, 3 * k))

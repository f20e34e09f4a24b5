"""Input checks and the module workspace limits of the constant-curvature kinematics.

``L0 < L < L0 + 0.8 L0`` and ``0 <= beta <= 2 pi / 3`` (``params.ModuleParams``):
``check_cc`` refuses targets outside them, ``clip_cc`` moves them in.
"""

from __future__ import annotations

import numpy as np

from stiffflop_sim.errors import UserInputError
from stiffflop_sim.params import DEFAULT

__all__ = [
    "LIMIT_TOLERANCE",
    "MAX_BETA",
    "MAX_ELONGATION",
    "as_checked_array",
    "check_cc",
    "clip_cc",
]

# the default workspace limits, from the one source of robot numbers (params.ModuleParams)
MAX_ELONGATION = DEFAULT.module.max_elongation
MAX_BETA = DEFAULT.module.max_beta  # rad
# relative slack on the L bounds and the beta upper bound: the XML keeps 6 significant digits, so
# the calibrated rest length is 0.05000003 m for the 0.05 m of params.py (L0 itself is allowed)
LIMIT_TOLERANCE = 1e-6


# ----------------------------------------------------------------------------- validation


def as_checked_array(value, name: str, trailing: tuple[int | None, ...]) -> np.ndarray:
    """``value`` as a finite float array whose last dims match ``trailing`` (None: any)."""
    array = np.asarray(value, dtype=float)
    tail = array.shape[array.ndim - len(trailing) :] if array.ndim >= len(trailing) else ()
    if len(tail) != len(trailing) or any(
        n is not None and n != t for n, t in zip(trailing, tail, strict=True)
    ):
        expected = "(..., " + ", ".join("K" if n is None else str(n) for n in trailing) + ")"
        raise UserInputError(f"{name} must have shape {expected}, got {array.shape}")
    if None in trailing and 0 in tail:
        raise UserInputError(f"{name} must hold at least one module (K >= 1), got {array.shape}")
    if not np.isfinite(array).all():
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
        where = f"{name}{list(index)}" if index else name
        raise UserInputError(f"{name} must be finite, got {where} = {array[index]}")
    return array


def _wrap_angle(angle):
    """Angle wrapped to (-pi, pi]."""
    wrapped = np.pi - np.mod(np.pi - angle, 2.0 * np.pi)
    return np.where(wrapped <= -np.pi, wrapped + 2.0 * np.pi, wrapped)


# ----------------------------------------------------------------------------- limits


def _limits(cc, rest_length, max_elongation, max_beta):
    rest_length = np.asarray(rest_length, dtype=float)
    if not np.all(np.isfinite(rest_length)) or np.any(rest_length <= 0.0):
        raise UserInputError(f"rest_length must be finite and > 0 m, got {rest_length}")
    if not np.isfinite(max_elongation) or max_elongation < 0.0:
        raise UserInputError(f"max_elongation must be finite and >= 0, got {max_elongation}")
    if not np.isfinite(max_beta) or max_beta <= 0.0:
        raise UserInputError(f"max_beta must be finite and > 0 rad, got {max_beta}")
    try:
        lower = np.broadcast_to(rest_length, cc.shape[:-1])  # L0
    except ValueError:
        raise UserInputError(
            f"rest_length of shape {rest_length.shape} does not broadcast to the modules "
            f"{cc.shape[:-1]} of cc"
        ) from None
    upper = (1.0 + max_elongation) * lower  # L0 + 0.8 L0
    return lower, upper


def _format_beta_limit(max_beta: float) -> str:
    if np.isclose(max_beta, MAX_BETA, rtol=0.0, atol=1e-12):
        return f"{max_beta:.3f} rad (2*pi/3)"
    return f"{max_beta:.3f} rad"


def check_cc(
    cc,
    *,
    rest_length,
    max_elongation: float = MAX_ELONGATION,
    max_beta: float = MAX_BETA,
    name: str = "cc",
) -> np.ndarray:
    """Validate chains ``cc`` (..., K, 3) against the module workspace; return them as floats.

    Requires ``L`` in ``[L0, (1 + max_elongation) L0]`` (``L0 = rest_length``, scalar or
    broadcastable to (..., K)) and ``beta`` in ``[0, max_beta]``; alpha is free. The
    L bounds and the beta upper bound accept a relative slack of ``LIMIT_TOLERANCE``.
    Raises ValueError naming the first offending entry, e.g.
    ``cc[12, 1, 2] (beta) = 2.5 rad exceeds the module limit 2.094 rad (2*pi/3)``.
    """
    cc = as_checked_array(cc, name, (None, 3))
    lower, upper = _limits(cc, rest_length, max_elongation, max_beta)
    length, beta = cc[..., 0], cc[..., 2]
    slack = LIMIT_TOLERANCE * upper
    bad_length = (length < lower - slack) | (length > upper + slack)
    bad_beta = (beta < 0.0) | (beta > max_beta * (1.0 + LIMIT_TOLERANCE))
    n_bad = int(np.count_nonzero(bad_length) + np.count_nonzero(bad_beta))
    if n_bad == 0:
        return cc
    more = f" ({n_bad - 1} more entries out of range)" if n_bad > 1 else ""
    first = np.argwhere(bad_length | bad_beta)[0]
    module = tuple(int(i) for i in first)
    if bad_length[module]:
        index = ", ".join(str(i) for i in module + (0,))
        raise UserInputError(
            f"{name}[{index}] (L) = {length[module]:.6g} m is outside the allowed length "
            f"range [{lower[module]:.6g}, {upper[module]:.6g}] m (rest length to "
            f"(1 + {max_elongation:g}) * rest length){more}"
        )
    index = ", ".join(str(i) for i in module + (2,))
    if beta[module] < 0.0:
        raise UserInputError(
            f"{name}[{index}] (beta) = {beta[module]:.6g} rad is negative; beta must lie in "
            f"[0, {_format_beta_limit(max_beta)}]{more}"
        )
    raise UserInputError(
        f"{name}[{index}] (beta) = {beta[module]:.6g} rad exceeds the module limit "
        f"{_format_beta_limit(max_beta)}{more}"
    )


def clip_cc(
    cc,
    *,
    rest_length,
    max_elongation: float = MAX_ELONGATION,
    max_beta: float = MAX_BETA,
) -> tuple[np.ndarray, int]:
    """Clip chains ``cc`` (..., K, 3) into the module workspace.

    ``L`` is clipped to ``[L0, (1 + max_elongation) L0]`` and ``beta`` to
    ``[0, max_beta]``; a negative beta is first reflected (``beta -> -beta``,
    ``alpha -> alpha + pi``, the same arc). alpha is wrapped to (-pi, pi]. Returns the
    clipped array and the number of modules (rows) whose L or beta were out of range;
    wrapping alpha alone does not count.
    """
    cc = as_checked_array(cc, "cc", (None, 3))
    lower, upper = _limits(cc, rest_length, max_elongation, max_beta)
    length, alpha, beta = cc[..., 0], cc[..., 1], cc[..., 2]
    negative = beta < 0.0
    alpha = np.where(negative, alpha + np.pi, alpha)  # [L, a, -b] is the arc [L, a + pi, b]
    beta = np.abs(beta)
    clipped_length = np.clip(length, lower, upper)
    clipped_beta = np.minimum(beta, max_beta)
    changed = negative | (clipped_length != length) | (clipped_beta != beta)
    clipped = np.stack([clipped_length, _wrap_angle(alpha), clipped_beta], axis=-1)
    return clipped, int(np.count_nonzero(changed))

"""Numerical helpers of the reference (``reference.prepare``), pure numpy and free of the
``Reference`` dataclass: the PCHIP fit and its sampling, closed-form 3x3 inverses over a batch,
and block-diagonal stacking.

``pchip_coefficients`` and ``pchip_values`` re-implement scipy's ``PchipInterpolator`` and
``PPoly`` evaluation by the same operations in the same order, so the numbers are scipy's to the
bit (tested in ``tests/control/test_reference_fast.py``), but without scipy's input checks: the
reference validates its trajectory once (``reference.validate_trajectory``), and the checks cost
more than the fit itself on a rollout's knots.  ``inverse3`` inverts a whole batch of 3x3
matrices by the adjugate in a few numpy calls instead of one LAPACK call per matrix.
"""

from __future__ import annotations

import numpy as np

__all__ = ["block_diagonal", "inverse3", "pchip_coefficients", "pchip_values"]


def block_diagonal(blocks: np.ndarray) -> np.ndarray:
    """(M, K, 3, 3) blocks -> (M, 3K, 3K) block-diagonal matrices."""
    n, k = blocks.shape[:2]
    out = np.zeros((n, 3 * k, 3 * k))
    for i in range(k):
        out[:, 3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = blocks[:, i]
    return out


def pchip_coefficients(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The PCHIP interpolant's polynomial coefficients (4, T-1, ...) of knots y (T, ...) at
    x (T,), T >= 2: ``scipy.interpolate.PchipInterpolator(x, y, axis=0).c``, by the same
    operations (the same numbers to the bit, tested) without its input checks, which cost
    more than the fit on a rollout's 51 knots."""
    xv = x.reshape((-1,) + (1,) * (y.ndim - 1))
    hk = xv[1:] - xv[:-1]
    mk = (y[1:] - y[:-1]) / hk  # the secant slopes, also CubicHermiteSpline's
    dk = np.empty_like(y)
    if y.shape[0] == 2:  # two knots: the line through them
        dk[0] = dk[1] = mk[0]
    else:
        smk = np.sign(mk)
        condition = (smk[1:] != smk[:-1]) | (mk[1:] == 0) | (mk[:-1] == 0)
        w1 = 2 * hk[1:] + hk[:-1]
        w2 = hk[1:] + 2 * hk[:-1]
        with np.errstate(divide="ignore", invalid="ignore"):  # where condition excludes
            whmean = (w1 / mk[:-1] + w2 / mk[1:]) / (w1 + w2)
            dk[1:-1] = np.where(condition, 0.0, 1.0 / whmean)
        # both ends by the one-sided three-point estimate (Moler, pchiptx.m)
        h0, h1, m0, m1 = hk[[0, -1]], hk[[1, -2]], mk[[0, -1]], mk[[1, -2]]
        d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
        mask = np.sign(d) != np.sign(m0)
        mask2 = (np.sign(m0) != np.sign(m1)) & (np.abs(d) > 3.0 * np.abs(m0))
        dk[[0, -1]] = np.where(mask, 0.0, np.where(mask2, 3.0 * m0, d))
    t = (dk[:-1] + dk[1:] - 2 * mk) / hk
    c = np.empty((4,) + mk.shape)
    np.divide(t, hk, out=c[0])
    np.subtract((mk - dk[:-1]) / hk, t, out=c[1])
    c[2], c[3] = dk[:-1], y[:-1]
    return c


def pchip_values(c: np.ndarray, x: np.ndarray, t: np.ndarray, *, rate: bool = False):
    """The piecewise cubic with coefficients c (4, ..., T-1) (``PPoly``'s c with the interval
    axis moved last) on breakpoints x (T,) at t (N,) within [x[0], x[-1]]: values (..., N), and
    with ``rate`` also first derivatives, as ``PPoly(c, x)(t)`` and ``.derivative()(t)``
    evaluate them (the same sums in the same order: c3 + c2 s + c1 s^2 + c0 s^3, s = t - x_i).
    The samples run along the last axis, where numpy's loops are long."""
    i = np.minimum(np.searchsorted(x, t, side="right") - 1, x.size - 2)  # t >= x[0]
    s = t - x[i]
    c = c[..., i]
    s2 = s * s
    values = ((c[3] + c[2] * s) + c[1] * s2) + c[0] * (s2 * s)
    if not rate:
        return values
    return values, (c[2] + (c[1] * 2.0) * s) + (c[0] * 3.0) * s2


def inverse3(a: np.ndarray) -> np.ndarray:
    """Inverses (3, 3, ...) of the 3x3 matrices a (3, 3, ...): adj(a) / det(a), the cofactors
    a[i+1, j+1] a[i+2, j+2] - a[i+1, j+2] a[i+2, j+1] from a periodically extended copy (a few
    numpy calls for the whole batch instead of one LAPACK call per matrix).
    ``LinAlgError`` if a matrix is singular or not finite."""
    ext = np.empty((5, 5) + a.shape[2:])  # ext[i, j] = a[i % 3, j % 3]
    ext[:3, :3] = a
    ext[3:, :3] = a[:2]
    ext[:, 3:] = ext[:, :2]
    cofactor = ext[1:4, 1:4] * ext[2:5, 2:5] - ext[1:4, 2:5] * ext[2:5, 1:4]
    det = np.einsum("j...,j...->...", a[0], cofactor[0])
    if not (np.abs(det) > 0.0).all():
        raise np.linalg.LinAlgError("singular or non-finite 3x3 matrix")
    return cofactor.swapaxes(0, 1) / det

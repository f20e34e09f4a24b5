"""Exact box-constrained linear least squares, one problem or a batch of them at once.

``box_lstsq_batch`` solves argmin |A x - b|^2 subject to lo <= x <= hi for B small problems
of full column rank together (the strictly convex case of BVLS, Stark & Parker 1995); the
feasibility projections (``feasibility``) solve one such problem per sample and Gauss-Newton
step, in the chamber pressures.
"""

from __future__ import annotations

import numpy as np

__all__ = ["box_lstsq", "box_lstsq_batch"]


def box_lstsq(a_mat: np.ndarray, b_vec: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """argmin |A x - b|^2 subject to lo <= x <= hi, exactly, for A (m, n) of rank n
    (``box_lstsq_batch`` of one problem)."""
    return box_lstsq_batch(a_mat[None], b_vec[None], lo, hi)[0]


def box_lstsq_batch(
    a_mat: np.ndarray,
    b_vec: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    x_start: np.ndarray | None = None,
):
    """argmin |A_b x - b_b|^2 subject to lo <= x <= hi, exactly, for each of the problems
    A (B, m, n) of rank n, b (B, m); bounds (n,) or (B, n).  Returns x (B, n).

    ``x_start`` (B, n), inside the box: where to start instead of the clipped unconstrained
    solution, e.g. the answer to a nearby problem (the previous Gauss-Newton step's): its
    active set is often this one's, and then one inner step ends the solve.  The answer is the
    same minimiser, computed from the same final free set, so the same numbers.

    The strictly convex case of BVLS (Stark & Parker 1995) on the normal equations
    G x = c, G = A^T A, c = A^T b: a primal active-set method.  The free set F starts as
    the variables strictly inside the box at the clipped unconstrained solution; each inner
    step solves G_FF z_F = c_F - G_FB x_B and walks from x towards z until a free variable
    meets its bound (which then leaves F); once z is inside, a bound variable whose multiplier
    has the wrong sign (gradient g = G x - c pointing out of the box: g_j < 0 at lo, > 0 at hi)
    joins F.  Strict convexity makes every step decrease |A x - b|, so no active set repeats
    and the loop ends at the KKT point, the unique minimiser.  All problems step together,
    each on its own active set (the bound rows of G_FF z_F = ... become identity rows, so one
    batched solve serves every free set); a finished problem stays as it is.
    """
    gram = np.swapaxes(a_mat, -1, -2) @ a_mat
    rhs = (np.swapaxes(a_mat, -1, -2) @ b_vec[..., None])[..., 0]
    n_batch, n = rhs.shape
    lo, hi = np.broadcast_to(lo, rhs.shape), np.broadcast_to(hi, rhs.shape)
    if x_start is None:
        x = np.linalg.solve(gram, rhs[..., None])[..., 0]
        done = np.all((x >= lo) & (x <= hi), axis=-1)
        x = np.where(done[:, None], x, np.clip(x, lo, hi))
    else:
        x = np.array(np.broadcast_to(x_start, rhs.shape), dtype=float)
        done = np.zeros(n_batch, dtype=bool)
    free = (x > lo) & (x < hi)
    # multipliers below this are round-off: |G x - c| is a difference of terms of this size
    tol = 1e-12 * (
        np.abs(rhs).max(axis=-1) + np.abs(gram).max(axis=(-1, -2)) * np.abs(x).max(axis=-1)
    )
    eye = np.eye(n, dtype=bool)
    for _ in range(4 * n * n + 4):  # each free set appears at most once; a cap against round-off
        going = np.flatnonzero(~done)  # only the unfinished problems: the rest stay as they are
        if going.size == 0:
            break
        x_g, free_g, finished = _inner_step(
            gram[going], rhs[going], x[going], free[going], lo[going], hi[going], tol[going], eye
        )
        x[going], free[going], done[going] = x_g, free_g, finished
    return x


def _inner_step(gram, rhs, x, free, lo, hi, tol, eye) -> tuple:
    """One inner step of ``box_lstsq_batch`` for unfinished problems: the new (x, free set,
    finished)."""
    both = free[:, :, None] & free[:, None, :]
    system = np.where(both, gram, eye)
    reduced = rhs - (gram @ np.where(free, 0.0, x)[..., None])[..., 0]
    z = np.linalg.solve(system, np.where(free, reduced, x)[..., None])[..., 0]
    below, above = free & (z < lo), free & (z > hi)
    walk = (below | above).any(axis=-1)
    finished = np.zeros(walk.shape, dtype=bool)
    if walk.any():
        # the largest step from x towards z that keeps every variable in the box
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(below, (lo - x) / (z - x), np.where(above, (hi - x) / (z - x), 1))
        first = step.min(axis=-1, keepdims=True)
        moved = x + first * (z - x)
        blocked = (below | above) & (step <= first)
        moved = np.where(blocked & below, lo, np.where(blocked & above, hi, moved))
        x = np.where(walk[:, None], moved, x)
        free = np.where(walk[:, None], free & ~blocked, free)
    inside = ~walk
    if inside.any():
        x = np.where(inside[:, None], z, x)
        grad = (gram @ x[..., None])[..., 0] - rhs
        wrong_sign = np.where(free, 0.0, np.where(x <= lo, -grad, grad))
        j = np.argmax(wrong_sign, axis=-1)
        worst = wrong_sign[np.arange(j.size), j]
        finished = inside & (worst <= tol)
        joins = inside & ~finished
        free = free.copy()
        free[np.flatnonzero(joins), j[joins]] = True
    return x, free, finished

"""The two projections of ``feasibility.Projector``, as functions of a projector (its public
chamber map ``.map``, ``.limits``, ``.gravity``, ``.pressures`` and module metric ``.metric``)
and of what the caller already has (the start's holding pressures, the gravity pressures).

- ``keep_tip``: Gauss-Newton towards the requested tip, all infeasible samples in one batch;
- ``project_modules``: each offending module of one sample alone, to its nearest feasible
  target, all offending modules in one batch.

Both only evaluate what their answer needs: the gravity load once per iterate (the band
check's for the first one, where the caller has it), and no second look at an iterate whose
pressures and limits were already checked; each box solve of the tip projection starts from
the previous Gauss-Newton step's answer (its active set rarely changes, the minimiser is the
same); dp/ds and its inverse are the map's closed forms.  The answers are those of the plain
per-sample recipe to round-off (``tests/control/test_feasibility.py``: 1e-12 m measured).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from stiffflop_sim.control.feasibility_box import box_lstsq_batch
from stiffflop_sim.kinematics import cc as kinematics
from stiffflop_sim.kinematics import chain

if TYPE_CHECKING:  # the projector imports this module: for the annotations only
    from stiffflop_sim.control.feasibility import Projector

__all__ = ["keep_tip", "project_modules"]

# The tip projection's residuals: TIP_WEIGHT * tip error (m) and the module metric (m) to the
# clipped target, so 1 mm of tip error weighs as 100 mm of module change: the metric only picks
# among the shapes with (nearly) the same tip.
TIP_WEIGHT = 100.0
# Gauss-Newton steps at most; a sample stops once it converged.  Most converge in a few, but
# some need more: of the helix recording's 2179 infeasible samples
# (136 policies), 90 had not converged after 10 steps, 2 after 15 and none after 20
# (docs/recordings_study.md).  Cut short, such a sample falls back to the per-module
# projection, 1.3-1.6 mm off in tip where its neighbours are 0.02 mm off.
TIP_PROJECTION_ITERATIONS = 30
TIP_PROJECTION_TOL = 1e-5  # m, Gauss-Newton stops when no module moves more (module metric)
MODULE_PROJECTION_PASSES = 3  # re-linearisations of one module's map per gravity evaluation
GRAVITY_PASSES = 4  # the gravity load depends on the shape: project, re-evaluate, repeat
BAND_INSET = 1.0  # Pa: projections aim this far inside the band, so the re-check passes


def keep_tip(
    projector: Projector,
    target: np.ndarray,
    clipped: np.ndarray,
    start: np.ndarray,
    start_pressures: np.ndarray | None = None,
    *,
    groups: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Mode ``"tip"``: feasible targets (B, K, 3) whose tips are locally nearest those of
    ``target`` (B, K, 3), for B samples at once, within ``projector``'s limits, holding
    pressures and module metric.  ``groups`` (B,): the trajectory each sample is of, for
    several trajectories projected together (None: one): the gravity load is evaluated per
    group, on the rows the group's own projection would evaluate, so each gets its numbers
    as if projected alone (the rest of a step is per sample).

    Gauss-Newton from ``start``: each step linearises p(s) and the tip y(s) and solves a box
    least squares in the pressures x, with s = s_now + G^-1 (x - p_now) (G = dp/ds per module);
    residuals TIP_WEIGHT (y - y_target) and the module metric (s - s_clipped).  A sample stops
    once converged (no module moved more than TIP_PROJECTION_TOL and its pressures are in the
    band).  ``start_pressures`` (B, K, 3): the holding pressures of ``start`` where the caller
    has them (the band check's), else they are evaluated.  Returns (targets, converged (B,)):
    where the last iterate is feasible, it and True, else the lowest-cost iterate that was
    feasible as it stood (NaN if none) and False.
    """
    n_batch, k = start.shape[:2]
    limits, cmap = projector.limits, projector.map
    metric = projector.metric.ravel()  # (3K,)
    goal_tip = kinematics.tip_pose(target)[0]  # (B, 3)
    s_target = kinematics.bending_vector(clipped).reshape(n_batch, -1)
    current = kinematics.bending_vector(start)  # (B, K, 3)
    box = ((limits.lo + BAND_INSET).ravel(), (limits.hi - BAND_INSET).ravel())
    best = np.full((n_batch, k, 3), np.nan)
    best_cost = np.full(n_batch, np.inf)
    moved = np.full(n_batch, np.inf)
    going = np.ones(n_batch, dtype=bool)
    checked = np.zeros(n_batch, dtype=bool)  # stopped at an iterate inside band and limits
    x_last = None  # the previous step's pressures (B, 3K): the next box solve starts there
    upper = (1.0 + limits.max_elongation) * limits.rest_length
    for iteration in range(TIP_PROJECTION_ITERATIONS):
        idx = np.flatnonzero(going)
        now = current[idx]
        if iteration == 0:  # the start as given (no round trip through the bending vector)
            cc_now = np.asarray(start, dtype=float)
            if start_pressures is None:
                p0 = _pressures(projector, cc_now, groups)
            else:
                p0 = start_pressures
        else:
            cc_now = kinematics.cc_from_bending_vector(now)
            p0 = _pressures(projector, cc_now, None if groups is None else groups[idx])
        tip_now, jac_tip = _tip_and_jacobian(now)
        inside = ~limits.outside_band(p0).any(axis=-1)
        within = np.all(
            (cc_now[..., 0] >= limits.rest_length)
            & (cc_now[..., 0] <= upper)
            & (cc_now[..., 2] <= limits.bend_cap),
            axis=-1,
        )
        flat_now = now.reshape(idx.size, -1)
        cost = TIP_WEIGHT**2 * np.sum((tip_now - goal_tip[idx]) ** 2, axis=-1) + np.sum(
            (metric * (flat_now - s_target[idx])) ** 2, axis=-1
        )
        better = inside & within & (cost < best_cost[idx])
        best[idx[better]], best_cost[idx[better]] = cc_now[better], cost[better]
        stop = (moved[idx] < TIP_PROJECTION_TOL) & inside
        going[idx[stop]] = False  # converged, and no pressure left outside the band
        checked[idx[stop & within]] = True  # its answer is this iterate: checked already
        keep = np.flatnonzero(~stop)
        if keep.size == 0:
            break
        idx, now, flat_now = idx[keep], now[keep], flat_now[keep]
        cc_now, tip_now, jac_tip = cc_now[keep], tip_now[keep], jac_tip[keep]
        p0 = p0[keep].reshape(keep.size, -1)
        blocks = cmap.bending_jacobian(now)  # (B, K, 3, 3): ds/dp = G^-1
        inv = np.zeros((keep.size, 3 * k, 3 * k))
        for i in range(k):
            inv[:, 3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = blocks[:, i]
        jac = jac_tip @ inv  # d tip / dp
        a_mat = np.concatenate([TIP_WEIGHT * jac, metric[:, None] * inv], axis=1)
        b_vec = np.concatenate(
            [
                TIP_WEIGHT * (goal_tip[idx] - tip_now + (jac @ p0[..., None])[..., 0]),
                metric * (s_target[idx] - flat_now + (inv @ p0[..., None])[..., 0]),
            ],
            axis=-1,
        )
        x = box_lstsq_batch(a_mat, b_vec, *box, None if x_last is None else x_last[idx])
        if x_last is None:
            x_last = np.empty((n_batch, 3 * k))
        x_last[idx] = x
        step = (inv @ (x - p0)[..., None])[..., 0].reshape(keep.size, k, 3)
        current[idx] = now + step
        moved[idx] = np.max(np.abs(step.reshape(keep.size, -1) * metric), axis=-1)
    result = limits.clip(kinematics.cc_from_bending_vector(current))
    # a stopped sample's answer is its last iterate, whose pressures were in the band and
    # whose limits held (so the clip only re-wraps alpha): re-check only the others
    feasible = checked.copy()
    rest = np.flatnonzero(~checked)
    if rest.size:
        held = _pressures(projector, result[rest], None if groups is None else groups[rest])
        feasible[rest] = ~limits.outside_band(held).any(axis=-1)
    # the last step overshot: the best feasible iterate, if any
    return np.where(feasible[:, None, None], result, best), feasible


def _pressures(projector: Projector, cc: np.ndarray, groups: np.ndarray | None) -> np.ndarray:
    """``projector.pressures(cc)`` (B, K, 3), one call per group of ``groups`` (B,) on that
    group's rows in order (None: one call): the gravity load's route and numbers depend on
    the rows of a call (``statics.Statics.gravity_along``)."""
    if groups is None:
        return projector.pressures(cc)
    out = np.empty(cc.shape)
    for group in np.unique(groups):
        rows = groups == group
        out[rows] = projector.pressures(cc[rows])
    return out


def _tip_and_jacobian(bending: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tips (B, 3) and tip Jacobians (B, 3, 3K) of the chains of bending vectors ``bending``
    (B, K, 3): ``kinematics.tip_pose`` and ``tip_jacobian`` in one pass, from the bending
    vectors the iteration has (no round trip through [L, alpha, beta])."""
    n, k = bending.shape[:2]
    parts = chain.components(bending)
    tip, jac = chain.tip_and_jacobian(parts, np.hypot(parts[1], parts[2]))
    return tip.T, jac.transpose(3, 0, 2, 1).reshape(n, 3, 3 * k)


def project_modules(
    projector: Projector, cc_n: np.ndarray, p_grav: np.ndarray | None = None
) -> np.ndarray:
    """Mode ``"module"``: each offending module of ``cc_n`` (K, 3) to its nearest feasible
    target in the metric |dL|^2 + (L0 |db|)^2, the others unchanged.  ``p_grav`` (K, 3): the
    gravity pressures at ``cc_n`` where the caller has them (the band check's)."""
    limits = projector.limits
    clipped = np.array(cc_n, dtype=float)
    for n in range(GRAVITY_PASSES):
        if n > 0 or p_grav is None:
            p_grav = (
                np.zeros_like(limits.lo)
                if projector.gravity is None
                else projector.gravity(clipped[None])[0]
            )
        bending = kinematics.bending_vector(clipped)
        bad = np.flatnonzero(limits.outside_band(projector.map.pressures(bending) + p_grav))
        if bad.size == 0:
            break
        bending[bad] = _project_each(projector, bad, bending, p_grav)
        clipped = limits.clip(kinematics.cc_from_bending_vector(bending))
    return clipped


def _project_each(
    projector: Projector, rows: np.ndarray, bending: np.ndarray, p_extra: np.ndarray
) -> np.ndarray:
    """Bending vectors (R, 3) of the modules ``rows`` (R,) nearest their rows of ``bending``
    (K, 3) whose pressures, with the fixed load ``p_extra`` (K, 3) Pa, lie BAND_INSET inside
    the band: box least squares in x = p, s = s_now + G^-1 (x - p_now), re-linearised
    MODULE_PROJECTION_PASSES times; each module alone (the maps do not couple), all at once."""
    cmap, limits = projector.map, projector.limits
    scale = projector.metric[rows]  # (R, 3)
    lo, hi = limits.lo[rows] + BAND_INSET, limits.hi[rows] - BAND_INSET
    goal = bending[rows]
    current = bending.copy()  # the other modules' rows stay as they are
    for _ in range(MODULE_PROJECTION_PASSES):
        now = current[rows]
        p0 = cmap.pressures(current)[rows] + p_extra[rows]
        inv = cmap.bending_jacobian(current)[rows]  # ds/dp = G^-1
        a_mat = scale[:, :, None] * inv
        b_vec = scale * (goal - now) + (a_mat @ p0[..., None])[..., 0]
        x = box_lstsq_batch(a_mat, b_vec, lo, hi)
        current[rows] = now + (inv @ (x - p0)[..., None])[..., 0]
    return current[rows]

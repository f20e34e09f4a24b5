"""Feasibility of constant-curvature targets: the limits, and the projection of those outside.

A module target [L, alpha, beta] (bending vector s = [L, beta cos alpha, beta sin alpha]) is
feasible when it lies inside the kinematic limits L0 <= L <= (1 + max_elongation) L0, beta <=
max_beta, inside the largest bend the identification measured (the map is not extrapolated)
and when every chamber pressure that holds it statically, p = P(s) + p_grav, lies in the
pressure band [margin, 1 - margin] p_max (the margin is kept free for feedback).  ``Limits``
holds these bounds; ``Projector.make_feasible`` moves infeasible targets to feasible ones:

- ``"tip"``: all modules of a sample move jointly to a feasible shape whose CC tip is locally
  nearest the requested tip: Gauss-Newton on the linearised chamber map and tip kinematics,
  each step a box least squares in the pressures, for all infeasible samples at once.  Local,
  not global: a planar request can stay in its plane and miss a tip an out-of-plane shape
  reaches.
- ``"module"``: each offending module alone moves to its nearest feasible target in the
  metric |dL|^2 + (L0 |db|)^2, whatever that does to the tip.

``feasibility_box.box_lstsq`` is the one exact box-constrained least-squares solver both use.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from . import kinematics
from .calibration import ChamberMap
from .errors import InfeasibleTargetError
from .feasibility_box import box_lstsq, box_lstsq_batch

__all__ = ["FEASIBILITY_MODES", "Limits", "Projector", "box_lstsq", "box_lstsq_batch"]

FEASIBILITY_MODES = ("tip", "module")
# The tip projection's residuals: TIP_WEIGHT * tip error (m) and the module metric (m) to the
# clipped target, so 1 mm of tip error weighs as 100 mm of module change: the metric only picks
# among the shapes with (nearly) the same tip.
TIP_WEIGHT = 100.0
TIP_PROJECTION_ITERATIONS = 10  # Gauss-Newton steps; the map is mildly non-linear
TIP_PROJECTION_TOL = 1e-5  # m, Gauss-Newton stops when no module moves more (module metric)
# the previous sample's answer starts the next solve only within this module-metric distance of
# its target: a trajectory sampled finely moves a few mm per sample; after a jump, a far warm
# start lands in worse local optima than the clipped target does
WARM_RADIUS = 0.01  # m
MODULE_PROJECTION_PASSES = 3  # re-linearisations of one module's map per gravity evaluation
GRAVITY_PASSES = 4  # the gravity load depends on the shape: project, re-evaluate, repeat
BAND_TOL = 1e-6  # Pa, round-off allowed when checking a pressure against the band
BAND_INSET = 1.0  # Pa: projections aim this far inside the band, so the re-check passes


@dataclasses.dataclass(frozen=True)
class Limits:
    """Bounds of feasible targets for K modules: lengths (K,) m, bends (K,) rad, band (K, 3) Pa."""

    rest_length: np.ndarray  # L0 (K,) m
    max_elongation: float  # L <= (1 + max_elongation) L0
    max_beta: float  # rad, the kinematic bending limit
    bend_cap: np.ndarray  # (K,) rad: min(max_beta, largest measured bend less the margin)
    lo: np.ndarray  # (K, 3) Pa, lowest allowed chamber pressure
    hi: np.ndarray  # (K, 3) Pa, highest allowed chamber pressure

    @classmethod
    def from_map(
        cls, cmap: ChamberMap, *, max_elongation: float, max_beta: float, pressure_margin: float
    ) -> Limits:
        """The band [margin, 1 - margin] p_max, and no bend beyond (1 - margin) max_bend."""
        margin = pressure_margin * cmap.max_pressure
        return cls(
            rest_length=cmap.rest_length,
            max_elongation=float(max_elongation),
            max_beta=float(max_beta),
            bend_cap=np.minimum(max_beta, cmap.max_bend * (1.0 - pressure_margin)),
            lo=margin,
            hi=cmap.max_pressure - margin,
        )

    def clip(self, cc: np.ndarray) -> np.ndarray:
        """Targets (..., K, 3) clipped into the length limits and the bend cap."""
        clipped, _ = kinematics.clip_cc(
            cc,
            rest_length=self.rest_length,
            max_elongation=self.max_elongation,
            max_beta=self.max_beta,
        )
        clipped[..., 2] = np.minimum(clipped[..., 2], self.bend_cap)
        return clipped

    def within(self, cc_n: np.ndarray) -> bool:
        """Is every module of ``cc_n`` (K, 3) inside the length limits and the bend cap?"""
        length, beta = cc_n[:, 0], cc_n[:, 2]
        return bool(
            np.all(length >= self.rest_length)
            and np.all(length <= (1.0 + self.max_elongation) * self.rest_length)
            and np.all(beta <= self.bend_cap)
        )

    def length_range(self, cmap: ChamberMap, beta: float, n_alpha: int = 72) -> np.ndarray:
        """(K, 2) m: the lengths at bend ``beta`` (rad) that every bending direction holds with
        all chamber pressures in the band, gravity aside (NaN where none does)."""
        out = np.full((self.rest_length.size, 2), np.nan)
        lengths = np.linspace(1.0, 1.0 + self.max_elongation, 2001)[:, None] * self.rest_length
        alpha = np.linspace(-np.pi, np.pi, n_alpha, endpoint=False)
        for i in range(self.rest_length.size):
            cc = np.zeros((lengths.shape[0], alpha.size, self.rest_length.size, 3))
            cc[..., 0] = self.rest_length  # the other modules straight at rest: no coupling
            cc[:, :, i, 0] = lengths[:, i, None]
            cc[:, :, i, 1] = alpha
            cc[:, :, i, 2] = beta
            pressures = cmap.pressures(kinematics.bending_vector(cc))[:, :, i]
            ok = ~self.outside_band(pressures[..., None, :])[..., 0]  # (lengths, alpha)
            held = ok.all(axis=1) & (beta <= self.bend_cap[i])
            if held.any():
                out[i] = lengths[held, i][[0, -1]]
        return out

    def outside_band(self, pressures: np.ndarray) -> np.ndarray:
        """Per module (..., K): does any chamber of ``pressures`` (..., K, 3) leave the band?"""
        return np.any((pressures < self.lo - BAND_TOL) | (pressures > self.hi + BAND_TOL), axis=-1)

    def check(self, cc: np.ndarray) -> None:
        """Raise ``InfeasibleTargetError`` for the first target (T, K, 3) outside the limits."""
        try:
            kinematics.check_cc(
                cc,
                rest_length=self.rest_length,
                max_elongation=self.max_elongation,
                max_beta=self.max_beta,
            )
        except ValueError as err:  # outside the kinematic limits: in strict mode, infeasible
            raise InfeasibleTargetError(str(err)) from err
        over = cc[..., 2] > self.bend_cap
        if over.any():
            n, i = (int(v) for v in np.argwhere(over)[0])
            raise InfeasibleTargetError(
                f"target cc[{n}, {i}] beta = {cc[n, i, 2]:.4f} rad exceeds the largest bend "
                f"the chambers produce, {self.bend_cap[i]:.4f} rad"
            )


class Projector:
    """Moves targets into the ``Limits`` (``make_feasible``), in mode ``"tip"`` or ``"module"``.

    ``gravity`` (cc (M, K, 3) -> Pa (M, K, 3), ``statics.Statics.gravity_along``) is the gravity
    feed-forward that the holding pressures include, or None when the controller applies none.
    """

    def __init__(
        self,
        cmap: ChamberMap,
        limits: Limits,
        *,
        mode: str = "tip",
        strict: bool = False,
        gravity: Callable[[np.ndarray], np.ndarray] | None = None,
    ):
        self.map, self.limits, self.mode, self.strict = cmap, limits, mode, strict
        self.gravity = gravity
        rest = cmap.rest_length
        self._metric = np.column_stack([np.ones_like(rest), rest, rest])  # |dL|, L0 |db|

    def pressures(self, cc: np.ndarray) -> np.ndarray:
        """Chamber pressures (..., K, 3) that hold shapes ``cc`` (..., K, 3) statically."""
        cc = np.asarray(cc, dtype=float)
        p = self.map.pressures(kinematics.bending_vector(cc))
        if self.gravity is None:
            return p
        return p + self.gravity(cc.reshape(-1, *cc.shape[-2:])).reshape(cc.shape)

    def make_feasible(self, cc: np.ndarray) -> tuple[np.ndarray, int]:
        """Feasible targets for ``cc`` (T, K, 3), and how many module targets moved.

        A target outside the kinematic limits or the bend cap is clipped to them; one that
        then needs a pressure outside the band is projected (``mode``); if the tip
        projection's last step is not feasible, it keeps the nearer-tipped of its best
        feasible iterate and the per-module projection.  ``strict`` raises instead.  The band
        is checked for all samples at once, and the tip projections of all infeasible samples
        run as one batch, each from its clipped target; one that does not converge is tried
        once more from the converged answer of the sample before it when that lies within
        ``WARM_RADIUS`` (the warm start), before the fallbacks.
        """
        cc = np.array(cc, dtype=float)
        limits = self.limits
        if self.strict:
            limits.check(cc)
        clipped = limits.clip(cc)
        holding = self.pressures(clipped)
        bad = limits.outside_band(holding)  # (T, K)
        rows = np.flatnonzero(bad.any(axis=-1))
        if rows.size and self.strict:
            n = int(rows[0])
            i = int(np.flatnonzero(bad[n])[0])
            raise InfeasibleTargetError(
                f"target cc[{n}, {i}] = {np.round(cc[n, i], 5).tolist()} needs chamber "
                f"pressures {np.round(holding[n, i] / 1e3, 2).tolist()} kPa,"
                f" outside the allowed [{limits.lo[i].min() / 1e3:.1f}, "
                f"{limits.hi[i].max() / 1e3:.1f}] kPa"
            )
        if rows.size:
            clipped[rows] = self._project_rows(cc[rows], clipped[rows], rows)
        # compare bending vectors: alpha is arbitrary at beta = 0 and wraps at +-pi
        difference = kinematics.bending_vector(clipped) - kinematics.bending_vector(cc)
        return clipped, int(np.any(np.abs(difference) > 1e-12, axis=-1).sum())

    def _project_rows(self, target, clipped, rows) -> np.ndarray:
        """The projections (R, K, 3) of the infeasible samples ``rows`` (R,) (targets and
        clipped targets (R, K, 3)): ``make_feasible``'s recipe."""
        out = np.full_like(clipped, np.nan)
        converged = np.zeros(rows.size, dtype=bool)
        if self.mode == "tip":
            out, converged = self._keep_tip(target, clipped, clipped)
            # warm start: from the previous sample's converged answer, if it is near
            retry = [
                r
                for r in range(1, rows.size)
                if not converged[r]
                and converged[r - 1]
                and rows[r - 1] == rows[r] - 1
                and self._metric_distance(clipped[r], clipped[r - 1]) <= WARM_RADIUS
            ]
            if retry:
                idx = np.array(retry)
                warm, warm_ok = self._keep_tip(target[idx], clipped[idx], out[idx - 1])
                take = warm_ok | np.isnan(out[idx]).any(axis=(-1, -2))
                out[idx[take]], converged[idx[take]] = warm[take], warm_ok[take]
        for r in np.flatnonzero(~converged):  # per module, or whichever keeps the tip nearer
            per_module = self._project_modules(clipped[r])
            goal_tip = kinematics.tip_pose(target[r])[0]
            if np.isnan(out[r]).any() or np.linalg.norm(
                kinematics.tip_pose(per_module)[0] - goal_tip
            ) < np.linalg.norm(kinematics.tip_pose(out[r])[0] - goal_tip):
                out[r] = per_module
        return out

    def _metric_distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """Largest module-metric difference (m) between targets a and b (K, 3)."""
        diff = kinematics.bending_vector(a) - kinematics.bending_vector(b)
        return float(np.max(np.abs(diff * self._metric)))

    def _keep_tip(self, target: np.ndarray, clipped: np.ndarray, start: np.ndarray) -> tuple:
        """Mode ``"tip"``: feasible targets (B, K, 3) whose tips are locally nearest those of
        ``target`` (B, K, 3), for B samples at once.

        Gauss-Newton from ``start``: each step linearises p(s) and the tip y(s) and solves a box
        least squares in the pressures x, with s = s_now + G^-1 (x - p_now) (G = dp/ds per
        module); residuals TIP_WEIGHT (y - y_target) and the module metric (s - s_clipped).  A
        sample stops once converged (no module moved more than TIP_PROJECTION_TOL and its
        pressures are in the band).  Returns (targets, converged (B,)): where the last iterate
        is feasible, it and True, else the lowest-cost iterate that was feasible as it stood
        (NaN if none) and False.
        """
        n_batch, k = start.shape[:2]
        limits = self.limits
        metric = self._metric.ravel()
        goal_tip = kinematics.tip_pose(target)[0]  # (B, 3)
        s_target = kinematics.bending_vector(clipped).reshape(n_batch, -1)
        current = kinematics.bending_vector(start)  # (B, K, 3)
        box = ((limits.lo + BAND_INSET).ravel(), (limits.hi - BAND_INSET).ravel())
        best = np.full((n_batch, k, 3), np.nan)
        best_cost = np.full(n_batch, np.inf)
        moved = np.full(n_batch, np.inf)
        going = np.ones(n_batch, dtype=bool)
        upper = (1.0 + limits.max_elongation) * limits.rest_length
        for _ in range(TIP_PROJECTION_ITERATIONS):
            idx = np.flatnonzero(going)
            now = current[idx]
            cc_now = kinematics.cc_from_bending_vector(now)
            p0 = self.pressures(cc_now)
            tip_now = kinematics.tip_pose(cc_now)[0]
            inside = ~limits.outside_band(p0).any(axis=-1)
            within = np.all(
                (cc_now[..., 0] >= limits.rest_length)
                & (cc_now[..., 0] <= upper)
                & (cc_now[..., 2] <= limits.bend_cap),
                axis=-1,
            )
            cost = TIP_WEIGHT**2 * np.sum((tip_now - goal_tip[idx]) ** 2, axis=-1) + np.sum(
                (metric * (now.reshape(idx.size, -1) - s_target[idx])) ** 2, axis=-1
            )
            better = inside & within & (cost < best_cost[idx])
            best[idx[better]], best_cost[idx[better]] = cc_now[better], cost[better]
            stop = (moved[idx] < TIP_PROJECTION_TOL) & inside
            going[idx[stop]] = False  # converged, and no pressure left outside the band
            keep = ~stop
            idx, now, cc_now, p0, tip_now = (
                idx[keep],
                now[keep],
                cc_now[keep],
                p0[keep],
                tip_now[keep],
            )
            if idx.size == 0:
                break
            p0 = p0.reshape(idx.size, -1)
            blocks = np.linalg.inv(self.map.pressure_jacobian(now))  # (B, K, 3, 3): ds/dp
            inv = np.zeros((idx.size, 3 * k, 3 * k))
            for i in range(k):
                inv[:, 3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = blocks[:, i]
            jac = kinematics.tip_jacobian(cc_now) @ inv  # d tip / dp
            a_mat = np.concatenate([TIP_WEIGHT * jac, metric[:, None] * inv], axis=1)
            b_vec = np.concatenate(
                [
                    TIP_WEIGHT * (goal_tip[idx] - tip_now + (jac @ p0[..., None])[..., 0]),
                    metric
                    * (s_target[idx] - now.reshape(idx.size, -1) + (inv @ p0[..., None])[..., 0]),
                ],
                axis=-1,
            )
            x = box_lstsq_batch(a_mat, b_vec, *box)
            step = (inv @ (x - p0)[..., None])[..., 0].reshape(idx.size, k, 3)
            current[idx] = now + step
            moved[idx] = np.max(np.abs(step.reshape(idx.size, -1) * metric), axis=-1)
        result = limits.clip(kinematics.cc_from_bending_vector(current))
        feasible = ~limits.outside_band(self.pressures(result)).any(axis=-1)
        # the last step overshot: the best feasible iterate, if any
        return np.where(feasible[:, None, None], result, best), feasible

    def _project_modules(self, cc_n: np.ndarray) -> np.ndarray:
        """Mode ``"module"``: each offending module of ``cc_n`` (K, 3) to its nearest feasible
        target in the metric |dL|^2 + (L0 |db|)^2, the others unchanged."""
        clipped = cc_n.copy()
        for _ in range(GRAVITY_PASSES):
            p_grav = (
                np.zeros_like(self.limits.lo)
                if self.gravity is None
                else self.gravity(clipped[None])[0]
            )
            bending = kinematics.bending_vector(clipped)
            bad = self.limits.outside_band(self.map.pressures(bending) + p_grav)
            if not bad.any():
                break
            for i in np.flatnonzero(bad):
                bending[i] = self._project_module(int(i), bending[i], p_grav[i])
            clipped = self.limits.clip(kinematics.cc_from_bending_vector(bending))
        return clipped

    def _project_module(self, i: int, bending: np.ndarray, p_extra: np.ndarray) -> np.ndarray:
        """Bending vector (3,) of module i nearest ``bending`` whose pressures, with the fixed
        load ``p_extra`` (3,) Pa, lie BAND_INSET inside the band: box least squares in x = p,
        s = s_now + G^-1 (x - p_now), re-linearised MODULE_PROJECTION_PASSES times."""
        one = self.map.module(i)
        scale = self._metric[i]
        lo, hi = self.limits.lo[i] + BAND_INSET, self.limits.hi[i] - BAND_INSET
        current = bending.copy()
        for _ in range(MODULE_PROJECTION_PASSES):
            p0 = one.pressures(current[None])[0] + p_extra
            inv = np.linalg.inv(one.pressure_jacobian(current[None])[0])
            a_mat = scale[:, None] * inv
            b_vec = scale * (bending - current) + a_mat @ p0
            current = current + inv @ (box_lstsq(a_mat, b_vec, lo, hi) - p0)
        return current

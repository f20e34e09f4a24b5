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

``feasibility_box.box_lstsq`` is the one exact box-constrained least-squares solver both use;
``feasibility_solve`` holds the two projections.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from stiffflop_sim.control.feasibility_solve import keep_tip, project_modules
from stiffflop_sim.errors import InfeasibleTargetError
from stiffflop_sim.kinematics import cc as kinematics
from stiffflop_sim.kinematics import limits as limits_module
from stiffflop_sim.physics.calibration import ChamberMap

__all__ = [
    "Limits",
    "Projector",
]

# the previous sample's answer starts the next solve only within this module-metric distance of
# its target: a trajectory sampled finely moves a few mm per sample; after a jump, a far warm
# start lands in worse local optima than the clipped target does
WARM_RADIUS = 0.01  # m
BAND_TOL = 1e-6  # Pa, round-off allowed when checking a pressure against the band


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
        clipped, _ = limits_module.clip_cc(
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
            limits_module.check_cc(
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
    ``metric`` (K, 3), read-only: the module metric's scale per bending-vector coordinate.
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
        self._metric.flags.writeable = False

    @property
    def metric(self) -> np.ndarray:
        """The module metric (K, 3), read-only: [1, L0, L0] per module, so that |metric * ds|
        of a bending-vector change ds = [dL, dbx, dby] (m, rad, rad) is |dL| and L0 |db| in m,
        the distance both projections minimise."""
        return self._metric

    def pressures(self, cc: np.ndarray) -> np.ndarray:
        """Chamber pressures (..., K, 3) that hold shapes ``cc`` (..., K, 3) statically."""
        cc = np.asarray(cc, dtype=float)
        return self.map.pressures(kinematics.bending_vector(cc)) + self._gravity(cc)

    def make_feasible(self, cc: np.ndarray) -> tuple[np.ndarray, int]:
        """Feasible targets for ``cc`` (T, K, 3), and how many module targets moved.

        A target outside the kinematic limits or the bend cap is clipped to them; one that
        then needs a pressure outside the band is projected (``mode``); if the tip
        projection's last step is not feasible, it keeps the nearer-tipped of its best
        feasible iterate and the per-module projection.  ``strict`` raises instead.  The band
        is checked for all samples at once, and the tip projections of all infeasible samples
        run as one batch, each from its clipped target; one that does not converge is tried
        once more from the converged answer of the sample before it when that lies within
        ``WARM_RADIUS`` (the warm start), before the fallbacks.  ``make_feasible_many`` of one
        trajectory.
        """
        return self.make_feasible_many([cc])[0]

    def make_feasible_many(self, ccs: Sequence[np.ndarray]) -> list[tuple[np.ndarray, int]]:
        """``[make_feasible(cc) for cc in ccs]``, the same numbers to the bit, with the tip
        projections of every trajectory's infeasible samples run as one batch (and their warm
        starts as another): the Gauss-Newton steps of a sample do not depend on its
        companions, and the gravity load is evaluated per trajectory, on the rows that
        trajectory's own projection would evaluate (``feasibility_solve.keep_tip``'s
        ``groups``).  The rest (clipping, the band check, the fallbacks) is per trajectory."""
        arms = [self._band_check(np.array(cc, dtype=float)) for cc in ccs]
        projected = iter(self._project_rows([arm for arm in arms if arm["rows"].size]))
        out = []
        for arm in arms:
            cc, clipped = arm["cc"], arm["clipped"]
            if arm["rows"].size:
                clipped[arm["rows"]] = next(projected)
            # compare bending vectors: alpha is arbitrary at beta = 0 and wraps at +-pi
            difference = kinematics.bending_vector(clipped) - kinematics.bending_vector(cc)
            out.append((clipped, int(np.any(np.abs(difference) > 1e-12, axis=-1).sum())))
        return out

    def _band_check(self, cc: np.ndarray) -> dict:
        """One trajectory's targets ``cc`` (T, K, 3) clipped and checked against the band: the
        targets, the clipped ones, the infeasible samples ``rows`` and their holding and
        gravity pressures.  ``strict``: ``InfeasibleTargetError`` for the first infeasible."""
        limits = self.limits
        if self.strict:
            limits.check(cc)
        clipped = limits.clip(cc)
        # as ``pressures``, with the gravity part kept: the projections start from it
        p_grav = self._gravity(clipped)
        holding = self.map.pressures(kinematics.bending_vector(clipped)) + p_grav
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
        return {
            "cc": cc,
            "clipped": clipped,
            "rows": rows,
            "holding": holding[rows],
            "p_grav": p_grav[rows],
        }

    def _project_rows(self, arms: list[dict]) -> list[np.ndarray]:
        """The projections (R, K, 3) of each trajectory's infeasible samples (``_band_check``'s
        ``arms``), in order: ``make_feasible``'s recipe, the tip projections of all
        trajectories together (``_keep_tip_many``)."""
        targets = [arm["cc"][arm["rows"]] for arm in arms]
        clipped = [arm["clipped"][arm["rows"]] for arm in arms]
        outs = [np.full_like(c, np.nan) for c in clipped]
        converged = [np.zeros(c.shape[0], dtype=bool) for c in clipped]
        if self.mode == "tip" and arms:
            # a sample that repeats another (a hold) has its answer: each distinct one once
            firsts = [
                _distinct_rows(np.concatenate([target, c], axis=-1))
                for target, c in zip(targets, clipped, strict=True)
            ]
            solved = self._keep_tip_many(
                [target[first] for target, (first, _) in zip(targets, firsts, strict=True)],
                [c[first] for c, (first, _) in zip(clipped, firsts, strict=True)],
                [arm["holding"][first] for arm, (first, _) in zip(arms, firsts, strict=True)],
            )
            for a, (out_a, ok_a) in enumerate(solved):
                inverse = firsts[a][1]
                outs[a], converged[a] = out_a[inverse], ok_a[inverse]
            # warm start: from the previous sample's converged answer, if it is near
            retries = [
                self._warm_retries(arm["rows"], c, ok)
                for arm, c, ok in zip(arms, clipped, converged, strict=True)
            ]
            with_retry = [a for a, idx in enumerate(retries) if idx.size]
            warm = self._keep_tip_many(
                [targets[a][retries[a]] for a in with_retry],
                [clipped[a][retries[a]] for a in with_retry],
                None,
                [outs[a][retries[a] - 1] for a in with_retry],
            )
            for a, (warm_a, warm_ok) in zip(with_retry, warm, strict=True):
                idx, out_a = retries[a], outs[a]
                take = warm_ok | np.isnan(out_a[idx]).any(axis=(-1, -2))
                out_a[idx[take]], converged[a][idx[take]] = warm_a[take], warm_ok[take]
        for arm, target, c, out_a, ok_a in zip(
            arms, targets, clipped, outs, converged, strict=True
        ):
            for r in np.flatnonzero(~ok_a):  # per module, or whichever keeps the tip nearer
                per_module = self._project_modules(c[r], arm["p_grav"][r])
                goal_tip = kinematics.tip_pose(target[r])[0]
                if np.isnan(out_a[r]).any() or np.linalg.norm(
                    kinematics.tip_pose(per_module)[0] - goal_tip
                ) < np.linalg.norm(kinematics.tip_pose(out_a[r])[0] - goal_tip):
                    out_a[r] = per_module
        return outs

    def _warm_retries(self, rows: np.ndarray, clipped: np.ndarray, converged) -> np.ndarray:
        """The infeasible samples (indices into ``rows``) to try again from the previous
        sample's converged answer: that sample is the one before in the trajectory and its
        target lies within ``WARM_RADIUS`` of this one's."""
        return np.array(
            [
                r
                for r in range(1, rows.size)
                if not converged[r]
                and converged[r - 1]
                and rows[r - 1] == rows[r] - 1
                and self._metric_distance(clipped[r], clipped[r - 1]) <= WARM_RADIUS
            ],
            dtype=int,
        )

    def _keep_tip_many(self, targets, clipped, start_pressures, starts=None) -> list[tuple]:
        """``_keep_tip`` of several trajectories' samples as one batch: per trajectory its
        targets, clipped targets, starts (None: the clipped ones) and the starts' holding
        pressures (None: evaluated), each (R_a, K, 3); returns per trajectory (targets,
        converged).  Each trajectory is a group of its own for the gravity load."""
        if not targets:
            return []
        counts = [t.shape[0] for t in targets]
        join = np.concatenate
        arguments = (
            join(targets),
            join(clipped),
            join(clipped if starts is None else starts),
            None if start_pressures is None else join(start_pressures),
        )
        if len(targets) == 1:
            out, ok = self._keep_tip(*arguments)
        else:
            groups = np.repeat(np.arange(len(targets)), counts)
            out, ok = self._keep_tip(*arguments, groups=groups)
        cuts = np.cumsum(counts)[:-1]
        return list(zip(np.split(out, cuts), np.split(ok, cuts), strict=True))

    def _metric_distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """Largest module-metric difference (m) between targets a and b (K, 3)."""
        diff = kinematics.bending_vector(a) - kinematics.bending_vector(b)
        return float(np.max(np.abs(diff * self._metric)))

    def _keep_tip(
        self,
        target: np.ndarray,
        clipped: np.ndarray,
        start: np.ndarray,
        start_pressures: np.ndarray | None = None,
        groups: np.ndarray | None = None,
    ) -> tuple:
        """Mode ``"tip"`` (``feasibility_solve.keep_tip``): feasible targets (B, K, 3) whose
        tips are locally nearest those of ``target`` (B, K, 3), Gauss-Newton from ``start``,
        and which converged (B,).  ``start_pressures`` (B, K, 3) Pa: the holding pressures of
        ``start`` where the caller has them (the band check's), else None; ``groups`` (B,):
        which trajectory each sample is of (None: one)."""
        return keep_tip(self, target, clipped, start, start_pressures, groups=groups)

    def _project_modules(self, cc_n: np.ndarray, p_grav: np.ndarray | None = None) -> np.ndarray:
        """Mode ``"module"`` (``feasibility_solve.project_modules``): each offending module of
        ``cc_n`` (K, 3) to its nearest feasible target, the others unchanged; ``p_grav``
        (K, 3): the gravity pressures at ``cc_n``, where known."""
        return project_modules(self, cc_n, p_grav)

    def _gravity(self, cc: np.ndarray) -> np.ndarray:
        """Gravity pressures (..., K, 3) at ``cc`` (..., K, 3); zero without a feed-forward."""
        if self.gravity is None:
            return np.zeros(cc.shape)
        return self.gravity(cc.reshape(-1, *cc.shape[-2:])).reshape(cc.shape)


def _distinct_rows(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The first occurrence (D,) of each distinct row of ``values`` (R, ...), in order, and
    for each row (R,) the index of its distinct row among them."""
    flat = values.reshape(values.shape[0], -1)
    _, first, inverse = np.unique(flat, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    position = np.empty_like(order)
    position[order] = np.arange(order.size)
    return first[order], position[inverse.reshape(-1)]

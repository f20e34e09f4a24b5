"""Constant-curvature controller: per-module targets [L, alpha, beta] -> chamber pressures.

Notation (per module i): the target state is the bending vector
s = [L, bx, by] = [L, beta cos(alpha), beta sin(alpha)] (smooth through beta = 0,
unlike alpha); p (3,) are the chamber pressures; y (3,) is the robot tip.

The pressure command at control instant n is

    p = P(s_ref + tau * ds_ref/dt) + p_grav(s_ref)                  feed-forward
        + G(s_ref) [ z_tip + kp * e + kd * de/dt + z_int ]             feedback
    e      = s_ref + z_tip - s_measured                                module-state error
    z_int += ki * dt * e              (frozen while a chamber saturates: anti-windup)
    z_tip += ki_tip * dt * J^+ (y_ref - y_measured)                   tip correction

- P is the identified closed-form chamber map (``calibration.ChamberMap``) and
  G = dP/ds its Jacobian;
- tau is the Kelvin-Voigt time of the model (damping / stiffness), so the
  velocity term cancels the viscous lag of the silicone;
- p_grav is the static gravity load at the target shape, projected onto the
  chambers in the compliance-weighted least-squares sense;
- J^+ is the damped pseudo-inverse of d y / d s (``kinematics.tip_jacobian``);
  the tip loop removes what module-level feedback cannot see (gravity bending a
  module away from constant curvature, discretisation, twist).

Everything that depends only on the reference is computed once in ``prepare``,
so a control update is a handful of small matrix-vector products.

Infeasible targets (outside L0 <= L <= 1.8 L0, beta <= 2 pi/3, or needing a
pressure outside the allowed band) are moved to a feasible one and counted;
``strict=True`` raises instead.  How they move is ``feasibility``:

- ``"tip"`` (default): the modules of that sample move *jointly* to a feasible shape
  whose CC tip is locally nearest the requested tip (Gauss-Newton on the linearised map
  and kinematics, each step an exact box least squares in the pressures, started from
  the clipped target or the previous sample's answer).  Local, not global: it keeps a
  reachable tip when the start lies in its basin (on the octopus imitation the largest
  tip shift of its 41 infeasible module targets drops from 11.5 mm to 0.02 mm, and the
  physics tip distance at t = 0.2 from 14.5 to 5.0 mm; kinematics: 5.8 mm), but a planar
  request can stay in its plane and miss a tip that an out-of-plane shape reaches.
- ``"module"``: each offending module alone moves to its nearest feasible target in
  the metric |dL|^2 + (L0 |db|)^2, whatever that does to the tip (the first version).
"""

from __future__ import annotations

import dataclasses
import itertools

import mujoco
import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.optimize import lsq_linear

from . import kinematics
from .calibration import ChamberMap, load_or_identify
from .robot import ArmLayout

__all__ = [
    "FEASIBILITY_MODES",
    "ControllerGains",
    "Reference",
    "CCController",
    "InfeasibleTargetError",
]


FEASIBILITY_MODES = ("tip", "module")
# The tip projection's residuals: TIP_WEIGHT * tip error (m) and the module metric (m) to the
# requested target, so 1 mm of tip error weighs as 100 mm of module change: the metric only
# picks among the shapes with (nearly) the same tip.  Measured: 10 left 0.26 mm of a
# reachable tip unreached, 100 leaves 0.003 mm.
TIP_WEIGHT = 100.0
TIP_PROJECTION_ITERATIONS = 10
# the previous sample's answer starts the next solve only within this module-metric distance of
# its target (octopus trajectories move at most 4 mm per sample; random knots gave worse local
# optima from a far warm start)
WARM_RADIUS = 0.01  # m
TIP_PROJECTION_TOL = 1e-5  # m, Gauss-Newton stops when no module moves more


class InfeasibleTargetError(ValueError):
    """A target outside the workspace or the pressure limits, in strict mode."""


@dataclasses.dataclass(frozen=True)
class ControllerGains:
    """Feedback gains; tuned on the default model (see tests/tip_error_thresholds.json)."""

    kp: float = 0.3  # proportional, on module state (dimensionless: units of the map)
    ki: float = 4.0  # 1/s, integral on module state
    kd: float = 0.04  # s, derivative on module state rate (active damping)
    antiwindup_time: float = 0.05  # s, back-calculation time constant
    rate_filter: float = 0.01  # s, time constant of the low-pass on measured rates
    ki_tip: float = 6.0  # 1/s, integral on the tip error through J^+
    tip_trim_length: float = 0.002  # m, bound on the tip loop's length correction
    tip_trim_bend: float = 0.1  # rad, bound on its bending correction
    ramp_time: float = 0.5  # s, minimum-jerk blend from the measured start into the target
    control_period: float = 0.005  # s: 200 Hz, a realistic pneumatic valve rate
    tip_damping: float = 0.05  # relative damping of the tip pseudo-inverse
    pressure_margin: float = 0.05  # fraction of p_max kept free at both ends for feedback
    velocity_feedforward: bool = True
    gravity_feedforward: bool = True

    def validate(self) -> None:
        names = (
            "kp",
            "ki",
            "kd",
            "ki_tip",
            "tip_damping",
            "tip_trim_length",
            "tip_trim_bend",
            "rate_filter",
            "ramp_time",
        )
        for name in names:
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"gain {name}={value} must be finite and >= 0")
        if not (np.isfinite(self.antiwindup_time) and self.antiwindup_time > 0):
            raise ValueError(f"antiwindup_time={self.antiwindup_time} s must be > 0")
        if not (np.isfinite(self.control_period) and self.control_period > 0):
            raise ValueError(f"control_period={self.control_period} s must be > 0")
        if not 0 <= self.pressure_margin < 0.5:
            raise ValueError(f"pressure_margin={self.pressure_margin} must lie in [0, 0.5)")


@dataclasses.dataclass
class Reference:
    """The reference sampled at the control instants, n = 0 .. M-1."""

    times: np.ndarray  # (M,) s
    cc: np.ndarray  # (M, K, 3) feasible targets [L, alpha, beta]
    bending: np.ndarray  # (M, K, 3) the same as bending vectors
    rate: np.ndarray  # (M, K, 3) their time derivative
    tip: np.ndarray  # (M, 3) target tip by CC kinematics, base frame
    p_ff: np.ndarray  # (M, K, 3) feed-forward pressures
    gain: np.ndarray  # (M, K, 3, 3) dp/ds
    gain_inv: np.ndarray  # (M, K, 3, 3) ds/dp
    tip_pinv: np.ndarray  # (M, K, 3, 3) damped J^+ split per module
    n_clipped: int  # module targets moved to a feasible one (``make_feasible``)
    projection_tip_shift: float  # m, the largest tip shift that moving them caused
    interpolant: PchipInterpolator  # bending vectors of the trajectory vs time
    ramp_offset: np.ndarray | None = None  # (K, 3) start state minus first target
    ramp_time: float = 0.0  # s

    def bending_at(self, t: np.ndarray) -> np.ndarray:
        """Reference bending vectors (N, K, 3) at times t (N,) s from the start."""
        t = np.asarray(t, dtype=float)
        out = self.interpolant(np.clip(t, 0.0, self.interpolant.x[-1]))
        if self.ramp_offset is not None:
            out = out + _ramp_weight(t, self.ramp_time)[0][:, None, None] * self.ramp_offset
        return out


def _ramp_weight(t: np.ndarray, ramp_time: float) -> tuple[np.ndarray, np.ndarray]:
    """w(t) = 1 - minimum jerk(t / T) and dw/dt: 1 at t = 0, 0 from t = T on."""
    tau = np.clip(np.asarray(t, dtype=float) / ramp_time, 0.0, 1.0)
    weight = 1.0 - tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    rate = -30.0 * tau**2 * (1.0 - tau) ** 2 / ramp_time
    return weight, rate


def _joint_targets(layout: ArmLayout, cc: np.ndarray, nq: int) -> np.ndarray:
    """qpos (nq,) that bends every joint of a module equally: the chain's CC shape."""
    qpos = np.zeros(nq)
    n_seg = layout.segments_per_module
    for i in range(layout.n_modules):
        length, alpha, beta = cc[i]
        phi = beta / n_seg
        # each hinge pair must turn e3 into the tangent t = (s cos alpha, s sin alpha, c),
        # s = sin phi, c = cos phi. Rx(a) Ry(b) e3 = (sin b, -sin a cos b, cos a cos b);
        # Ry(b) Rx(a) e3 = (cos a sin b, -sin a, cos a cos b).
        sx, sy, c = np.sin(phi) * np.cos(alpha), np.sin(phi) * np.sin(alpha), np.cos(phi)
        xy = (np.arctan2(-sy, c), np.arcsin(np.clip(sx, -1, 1)))
        yx = (np.arcsin(np.clip(-sy, -1, 1)), np.arctan2(sx, c))
        first = layout.x_before_y[i]
        qpos[layout.slide_qpos[i]] = (length - layout.rest_length[i]) / n_seg
        qpos[layout.bend_x_qpos[i]] = np.where(first, xy[0], yx[0])
        qpos[layout.bend_y_qpos[i]] = np.where(first, xy[1], yx[1])
    return qpos


class CCController:
    """Feed-forward + feedback pressure controller for one model."""

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        chamber_map: ChamberMap | None = None,
        gains: ControllerGains = ControllerGains(),
        strict: bool = False,
        max_elongation: float = kinematics.MAX_ELONGATION,
        max_beta: float = kinematics.MAX_BETA,
        feasibility: str = "tip",
    ):
        gains.validate()
        if feasibility not in FEASIBILITY_MODES:
            raise ValueError(
                f"feasibility={feasibility!r}; allowed: {', '.join(map(repr, FEASIBILITY_MODES))}"
            )
        self.feasibility = feasibility
        self.model = model
        self.layout = ArmLayout(model)
        self.map = chamber_map if chamber_map is not None else load_or_identify(model)
        self.gains = gains
        self.strict = strict
        self.max_elongation, self.max_beta = max_elongation, max_beta
        self.steps_per_control = max(1, int(round(gains.control_period / model.opt.timestep)))
        self.control_period = self.steps_per_control * model.opt.timestep
        # Kelvin-Voigt time of the chain: damping / stiffness of the joints
        stiff = model.jnt_stiffness[model.jnt_stiffness > 0]
        damp = model.dof_damping[model.jnt_dofadr[model.jnt_stiffness > 0]]
        self.tau = float(np.median(damp / stiff)) if gains.velocity_feedforward else 0.0
        self._blend = self.control_period / (gains.rate_filter + self.control_period)
        self._trim = np.array([gains.tip_trim_length, gains.tip_trim_bend, gains.tip_trim_bend])
        self._scratch = mujoco.MjData(model)
        self._compliance = np.zeros(model.nv)
        self._compliance[model.jnt_dofadr] = 1.0 / np.maximum(model.jnt_stiffness, 1e-12)
        self.reset()

    # ---- feasibility -----------------------------------------------------------------
    def _pressure_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        margin = self.gains.pressure_margin * self.map.max_pressure
        return margin, self.map.max_pressure - margin

    def gravity_pressures(self, cc: np.ndarray) -> np.ndarray:
        """Chamber pressures (K, 3) that hold the static gravity load at shape ``cc``."""
        model, data = self.model, self._scratch
        data.qpos[:] = _joint_targets(self.layout, cc, model.nq)
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        moment = np.zeros((model.nu, model.nv))
        mujoco.mju_sparse2dense(
            moment,
            data.actuator_moment,
            data.moment_rownnz,
            data.moment_rowadr,
            data.moment_colind,
        )
        # the chambers must supply qfrc_bias (gravity at rest); compliance-weighted fit
        weight = np.sqrt(self._compliance)
        act = self.layout.actuators.ravel()
        # actuator_moment includes the gear (= chamber area), so the solution is in Pa
        pressure, *_ = np.linalg.lstsq(
            (moment[act] * weight).T, data.qfrc_bias * weight, rcond=None
        )
        return pressure.reshape(self.layout.n_modules, 3)

    def static_stability(self, cc: np.ndarray) -> float:
        """Smallest eigenvalue of the arm's static stiffness at target ``cc`` (K, 3).

        The arm is put in the target shape with the feed-forward pressures; the
        stiffness H = -d(qfrc_passive + qfrc_actuator - qfrc_bias)/dq (central
        differences), symmetrised and scaled by the joint stiffnesses, is 1 for a
        bare spring chain. A negative value means the pose cannot be held open
        loop: gravity (e.g. a module held out past the horizontal) pulls it away
        faster than the silicone pushes it back.
        """
        model, data = self.model, self._scratch
        q0 = _joint_targets(self.layout, cc, model.nq)
        pressures = self.map.pressures(kinematics.bending_vector(cc)) + self.gravity_pressures(cc)
        data.ctrl[:] = self.layout.ctrl_from_pressures(np.clip(pressures, 0, self.map.max_pressure))

        def net_force(q):
            data.qpos[:] = q
            data.qvel[:] = 0.0
            mujoco.mj_forward(model, data)
            return data.qfrc_passive + data.qfrc_actuator - data.qfrc_bias

        step = 1e-6
        stiffness = np.empty((model.nv, model.nv))
        for j in range(model.nv):
            dq = np.zeros(model.nq)
            dq[j] = step  # hinge and slide joints only: qpos and qvel indices coincide
            stiffness[:, j] = -(net_force(q0 + dq) - net_force(q0 - dq)) / (2 * step)
        data.ctrl[:] = 0.0
        scale = np.sqrt(model.jnt_stiffness[model.dof_jntid])
        sym = 0.5 * (stiffness + stiffness.T) / np.outer(scale, scale)
        return float(np.linalg.eigvalsh(sym)[0])

    def make_feasible(self, cc: np.ndarray) -> tuple[np.ndarray, int]:
        """Move targets (T, K, 3) into the workspace and the pressure limits.

        A target outside the kinematic limits is clipped to them; one that then needs a
        chamber pressure outside the allowed band is projected (``feasibility``):
        ``"tip"`` moves all modules of that sample jointly to a feasible shape whose tip
        is locally nearest the requested tip (if its last step is not feasible: the nearer-
        tipped of its best feasible iterate and the ``"module"`` projection);
        ``"module"`` moves each offending module alone to its nearest feasible target in
        the metric |dL|^2 + (L0 |db|)^2.  Returns the feasible targets and the number of
        module targets that moved.
        """
        cc = np.array(cc, dtype=float)
        rest = self.map.rest_length
        clipped, moved = kinematics.clip_cc(
            cc, rest_length=rest, max_elongation=self.max_elongation, max_beta=self.max_beta
        )
        # no bend beyond what the identification measured (the map is not extrapolated)
        bend_cap = self.map.max_bend * (1.0 - self.gains.pressure_margin)
        over = clipped[..., 2] > bend_cap
        if over.any():
            if self.strict:
                n, i = (int(v) for v in np.argwhere(over)[0])
                raise InfeasibleTargetError(
                    f"target cc[{n}, {i}] beta = {cc[n, i, 2]:.4f} rad exceeds the largest bend "
                    f"the chambers produce, {bend_cap[i]:.4f} rad"
                )
            clipped[..., 2] = np.minimum(clipped[..., 2], bend_cap)
        if moved and self.strict:
            kinematics.check_cc(
                cc, rest_length=rest, max_elongation=self.max_elongation, max_beta=self.max_beta
            )
        lo, hi = self._pressure_bounds()
        warm = None  # the previous sample's joint projection: a close start for this one
        warm_target = None  # and the target it was projected from
        for n in range(cc.shape[0]):
            bad = self._outside_bounds(clipped[n], lo, hi)
            if not bad.any():
                warm = None
                continue
            if self.strict:
                i = int(np.flatnonzero(bad)[0])
                pressures = self._pressures(clipped[n])[i]
                raise InfeasibleTargetError(
                    f"target cc[{n}, {i}] = {np.round(cc[n, i], 5).tolist()} needs chamber "
                    f"pressures {np.round(pressures / 1e3, 2).tolist()} kPa, outside the"
                    f" allowed [{lo[i].min() / 1e3:.1f}, {hi[i].max() / 1e3:.1f}] kPa"
                )
            joint, converged = None, False
            if warm is not None and self._metric_distance(clipped[n], warm_target) > WARM_RADIUS:
                warm = None  # a jump in the trajectory: the last answer is no better a start
            warm_target = clipped[n].copy()
            if self.feasibility == "tip":
                start = clipped[n] if warm is None else warm
                joint, converged = self._keep_tip(cc[n], start, lo, hi)
            if not converged:  # per module, or whichever of the two keeps the tip nearer
                per_module = self._project_modules(clipped[n], lo, hi)
                goal_tip = kinematics.tip_pose(cc[n])[0]
                if joint is None or np.linalg.norm(
                    kinematics.tip_pose(per_module)[0] - goal_tip
                ) < np.linalg.norm(kinematics.tip_pose(joint)[0] - goal_tip):
                    joint = per_module
            warm = joint if converged else None
            clipped[n] = joint
        # compare bending vectors: alpha is arbitrary at beta = 0 and wraps at +-pi
        difference = kinematics.bending_vector(clipped) - kinematics.bending_vector(cc)
        changed = np.any(np.abs(difference) > 1e-12, axis=-1)
        return clipped, int(changed.sum())

    def _metric_distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """Largest module-metric difference (m) between targets a and b (K, 3)."""
        scale = np.column_stack(
            [np.ones_like(self.map.rest_length), self.map.rest_length, self.map.rest_length]
        )
        diff = kinematics.bending_vector(a) - kinematics.bending_vector(b)
        return float(np.max(np.abs(diff * scale)))

    def _pressures(self, cc_n: np.ndarray) -> np.ndarray:
        """Feed-forward chamber pressures (K, 3) that hold shape ``cc_n`` (K, 3) statically."""
        bending = kinematics.bending_vector(cc_n)
        if not self.gains.gravity_feedforward:
            return self.map.pressures(bending)
        return self.map.pressures(bending) + self.gravity_pressures(cc_n)

    def _outside_bounds(self, cc_n: np.ndarray, lo, hi, tol: float = 1e-6) -> np.ndarray:
        """Per module (K,): does holding ``cc_n`` need a pressure outside [lo, hi] (+- tol Pa)?"""
        pressures = self._pressures(cc_n)
        return np.any((pressures < lo - tol) | (pressures > hi + tol), axis=-1)

    def _project_modules(self, cc_n: np.ndarray, lo, hi) -> np.ndarray:
        """``feasibility="module"``: each offending module to its nearest feasible target."""
        clipped = cc_n.copy()
        # gravity depends on the shape, so project, re-evaluate gravity, and repeat
        for _ in range(4):
            p_grav = (
                self.gravity_pressures(clipped)
                if self.gains.gravity_feedforward
                else np.zeros_like(lo)
            )
            bending = kinematics.bending_vector(clipped)
            pressures = self.map.pressures(bending) + p_grav
            bad = np.any((pressures < lo - 1e-6) | (pressures > hi + 1e-6), axis=-1)
            if not bad.any():
                break
            for i in np.flatnonzero(bad):
                # aim 1 Pa inside the bounds so the re-linearised check passes
                bending[i] = self._project_module(
                    i, bending[i], p_grav[i], lo[i] + 1.0, hi[i] - 1.0
                )
            clipped = kinematics.cc_from_bending_vector(bending)
        return clipped

    def _keep_tip(self, target: np.ndarray, start: np.ndarray, lo, hi) -> tuple:
        """``feasibility="tip"``: feasible targets (K, 3) for all modules jointly whose tip is
        locally nearest the tip of ``target`` (K, 3).  Gauss-Newton from ``start`` on the linearised
        chamber map and tip kinematics, each step an exact box least squares in the
        pressures; residuals TIP_WEIGHT (y - y_target) and the module metric of
        ``_project_module`` to the clipped target (which picks the shape among those with
        the same tip).  Returns (targets, True) when the last iterate is feasible; if it leaves
        a pressure outside [lo, hi], (the lowest-cost iterate that was feasible as it stood,
        False), or (None, False) if there was none."""
        k = start.shape[0]
        rest = self.map.rest_length
        metric = np.column_stack([np.ones(k), rest, rest]).ravel()  # |dL|, L0 |db| per module
        goal_tip = kinematics.tip_pose(target)[0]
        s_target = kinematics.bending_vector(
            kinematics.clip_cc(
                target,
                rest_length=rest,
                max_elongation=self.max_elongation,
                max_beta=self.max_beta,
            )[0]
        ).ravel()
        current = kinematics.bending_vector(start)
        box = ((lo + 1.0).ravel(), (hi - 1.0).ravel())  # 1 Pa inside, as _project_module
        inv = np.zeros((3 * k, 3 * k))  # ds/dp, block diagonal
        moved = np.inf
        best, best_cost = None, np.inf  # lowest-cost iterate that is feasible as it stands
        for _ in range(TIP_PROJECTION_ITERATIONS):
            cc_now = kinematics.cc_from_bending_vector(current)
            p0 = self._pressures(cc_now).ravel()
            tip_now = kinematics.tip_pose(cc_now)[0]
            inside = np.all((p0 >= lo.ravel()) & (p0 <= hi.ravel()))
            if inside and self._within_limits(cc_now):
                cost = TIP_WEIGHT**2 * np.sum((tip_now - goal_tip) ** 2) + np.sum(
                    (metric * (current.ravel() - s_target)) ** 2
                )
                if cost < best_cost:
                    best, best_cost = cc_now, cost
            if moved < TIP_PROJECTION_TOL and inside:
                break  # converged, and the linearisation error left no pressure outside
            for i, block in enumerate(np.linalg.inv(self.map.pressure_jacobian(current))):
                inv[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = block
            jac = kinematics.tip_jacobian(cc_now) @ inv  # d tip / dp
            # s = current + inv (x - p0); residuals w (y - y_target), metric (s - s_target)
            a_mat = np.vstack([TIP_WEIGHT * jac, metric[:, None] * inv])
            b_vec = np.concatenate(
                [
                    TIP_WEIGHT * (goal_tip - tip_now + jac @ p0),
                    metric * (s_target - current.ravel() + inv @ p0),
                ]
            )
            x = lsq_linear(a_mat, b_vec, bounds=box, method="bvls").x
            step = (inv @ (x - p0)).reshape(k, 3)
            current = current + step
            moved = float(np.max(np.abs(step.ravel() * metric)))
        result = kinematics.cc_from_bending_vector(current)
        limited, _ = kinematics.clip_cc(
            result, rest_length=rest, max_elongation=self.max_elongation, max_beta=self.max_beta
        )
        bend_cap = self.map.max_bend * (1.0 - self.gains.pressure_margin)
        limited[:, 2] = np.minimum(limited[:, 2], bend_cap)
        if self._outside_bounds(limited, lo, hi).any():
            return best, False  # the last step overshot: the best feasible iterate, if any
        return limited, True

    def _within_limits(self, cc_n: np.ndarray) -> bool:
        """Inside L0 <= L <= (1 + max_elongation) L0 and beta <= min(max_beta, bend cap)?"""
        rest = self.map.rest_length
        cap = np.minimum(self.max_beta, self.map.max_bend * (1.0 - self.gains.pressure_margin))
        length, beta = cc_n[:, 0], cc_n[:, 2]
        return bool(
            np.all(length >= rest)
            and np.all(length <= (1.0 + self.max_elongation) * rest)
            and np.all(beta <= cap)
        )

    def _project_module(self, i, bending, p_extra, lo, hi) -> np.ndarray:
        rest = self.map.rest_length[i]
        scale = np.array([1.0, rest, rest])  # metric |dL|^2 + (L0 |db|)^2
        target = bending.copy()
        current = bending.copy()
        sub = _SubMap(self.map, i)
        for _ in range(3):  # re-linearise the mildly non-linear map
            p0 = sub.pressures(current) + p_extra
            jac = sub.jacobian(current)  # dp/ds (3, 3)
            # p(s) ~ p0 + jac (s - current); variables x = p, s = current + jac^-1 (p - p0)
            inv = np.linalg.inv(jac)
            a_mat = scale[:, None] * inv
            b_vec = scale * (target - current) + a_mat @ p0
            current = current + inv @ (_box_lstsq(a_mat, b_vec, lo, hi) - p0)
        # keep inside the kinematic workspace too
        current[0] = np.clip(current[0], rest, (1 + self.max_elongation) * rest)
        norm = np.hypot(current[1], current[2])
        if norm > self.max_beta:
            current[1:] *= self.max_beta / norm
        return current

    # ---- reference -------------------------------------------------------------------
    def prepare(
        self,
        times: np.ndarray,
        cc: np.ndarray,
        duration: float | None = None,
        *,
        start: np.ndarray | None = None,
        ramp_time: float | None = None,
    ) -> Reference:
        """Sample the trajectory (t (T,), cc (T, K, 3)) at the control instants.

        With ``start`` (the measured bending state (K, 3)), the reference blends from
        it into the trajectory by a minimum-jerk ramp of ``ramp_time`` seconds (default
        ``gains.ramp_time``), instead of asking for a step from wherever the arm is.
        """
        times = np.asarray(times, dtype=float)
        cc = np.asarray(cc, dtype=float)
        k = self.layout.n_modules
        if cc.ndim != 3 or cc.shape[1:] != (k, 3):
            raise ValueError(f"cc has shape {cc.shape}; expected (T, {k}, 3) for this model")
        if times.shape != (cc.shape[0],):
            raise ValueError(f"t has shape {times.shape}; expected ({cc.shape[0]},) to match cc")
        if not (np.isfinite(times).all() and np.isfinite(cc).all()):
            raise ValueError("t and cc must be finite (found NaN or inf)")
        if times.size > 1 and np.any(np.diff(times) <= 0):
            raise ValueError("t must be strictly increasing")
        if duration is None:
            duration = float(times[-1] - times[0]) if times.size > 1 else 0.0
        if duration < 0:
            raise ValueError(f"duration={duration} s must be >= 0")
        feasible, n_clipped = self.make_feasible(cc)
        shift = np.linalg.norm(
            kinematics.tip_pose(feasible)[0] - kinematics.tip_pose(cc)[0], axis=-1
        )
        bending = kinematics.bending_vector(feasible)
        if times.size == 1:
            times = np.array([times[0], times[0] + 1.0])
            bending = np.concatenate([bending, bending])
        interp = PchipInterpolator(times - times[0], bending, axis=0, extrapolate=False)
        n_ctrl = max(1, int(np.ceil(duration / self.control_period - 1e-9)) + 1)
        t_ctrl = np.arange(n_ctrl) * self.control_period
        t_eval = np.clip(t_ctrl, 0.0, times[-1] - times[0])
        s_ref = interp(t_eval)
        rate = interp.derivative()(t_eval)
        rate[t_ctrl > times[-1] - times[0]] = 0.0
        offset = None
        ramp_time = self.gains.ramp_time if ramp_time is None else float(ramp_time)
        if start is not None and ramp_time > 0:
            offset = np.asarray(start, dtype=float) - bending[0]
            weight, weight_rate = _ramp_weight(t_ctrl, ramp_time)
            s_ref = s_ref + weight[:, None, None] * offset
            rate = rate + weight_rate[:, None, None] * offset
        cc_ref = kinematics.cc_from_bending_vector(s_ref)
        tip, _ = kinematics.tip_pose(cc_ref)
        p_ff = self.map.pressures(s_ref + self.tau * rate)
        if self.gains.gravity_feedforward:
            p_ff = p_ff + self._gravity_along(cc_ref)
        gain = self.map.pressure_jacobian(s_ref)
        jac = kinematics.tip_jacobian(cc_ref)  # (M, 3, 3K)
        # pressure-weighted pseudo-inverse: the tip correction that changes the chamber
        # pressures least, W = blockdiag(G_i^T G_i), J^+ = W^-1 J^T (J W^-1 J^T + lam^2 I)^-1
        w_inv = np.linalg.inv(np.swapaxes(gain, -1, -2) @ gain)  # (M, K, 3, 3)
        jac_k = jac.reshape(n_ctrl, 3, k, 3)
        wj = np.einsum("mkab,mckb->mkac", w_inv, jac_k)  # W^-1 J^T per module, (M, K, 3, 3)
        jwj = np.einsum("mckb,mkbd->mcd", jac_k, wj)  # J W^-1 J^T, (M, 3, 3)
        lam2 = (self.gains.tip_damping * np.trace(jwj, axis1=-2, axis2=-1) / 3.0) ** 2
        inv = np.linalg.inv(jwj + lam2[:, None, None] * np.eye(3))
        pinv = np.einsum("mkac,mcd->mkad", wj, inv)  # (M, K, 3, 3)
        return Reference(
            times=t_ctrl,
            cc=cc_ref,
            bending=s_ref,
            rate=rate,
            tip=tip,
            p_ff=p_ff,
            gain=gain,
            gain_inv=np.linalg.inv(gain),
            tip_pinv=pinv,
            n_clipped=n_clipped,
            projection_tip_shift=float(shift.max()),
            interpolant=interp,
            ramp_offset=offset,
            ramp_time=ramp_time,
        )

    def _gravity_along(self, cc_ref: np.ndarray) -> np.ndarray:
        """Gravity pressures along the reference, evaluated on a coarse grid and interpolated."""
        n = cc_ref.shape[0]
        stride = max(1, n // 200)
        idx = np.unique(np.append(np.arange(0, n, stride), n - 1))
        samples = np.array([self.gravity_pressures(cc_ref[j]) for j in idx])
        out = np.empty((n,) + samples.shape[1:])
        flat = samples.reshape(len(idx), -1)
        for c in range(flat.shape[1]):
            out.reshape(n, -1)[:, c] = np.interp(np.arange(n), idx, flat[:, c])
        return out

    # ---- run time --------------------------------------------------------------------
    def reset(self) -> None:
        k = self.layout.n_modules
        self.z_int = np.zeros((k, 3))
        self.z_tip = np.zeros((k, 3))
        self.rate_f = np.zeros((k, 3))
        self.saturated_updates = 0

    def update(self, data: mujoco.MjData, ref: Reference, n: int) -> np.ndarray:
        """Chamber pressures (K, 3) at control instant ``n`` (clamped to the last one)."""
        n = min(n, ref.times.size - 1)
        g = self.gains
        dt = self.control_period
        layout = self.layout
        tip_err = ref.tip[n] - layout.tip_position(data)
        err = ref.bending[n] + self.z_tip - layout.bending_states(data)
        # first-order low-pass on the measured rate: keeps the D term off the chain's
        # fast internal modes, which a 200 Hz zero-order hold would otherwise excite
        self.rate_f += self._blend * (layout.bending_rates(data) - self.rate_f)
        command = self.z_tip + g.kp * err + g.kd * (ref.rate[n] - self.rate_f) + self.z_int
        pressures = ref.p_ff[n] + (ref.gain[n] @ command[:, :, None])[:, :, 0]
        clipped = np.clip(pressures, 0.0, self.map.max_pressure)
        if (clipped != pressures).any():
            # back-calculation anti-windup: what the clip removed, mapped back to state
            # units, bleeds out of the integrator with time constant g.antiwindup_time
            excess = (ref.gain_inv[n] @ (clipped - pressures)[:, :, None])[:, :, 0]
            self.z_int += dt * (g.ki * err + excess / g.antiwindup_time)
            self.saturated_updates += 1
        else:
            self.z_int += (dt * g.ki) * err
            # the tip loop trims small residuals; its authority is bounded
            self.z_tip += (g.ki_tip * dt) * (ref.tip_pinv[n] @ tip_err)
            np.clip(self.z_tip, -self._trim, self._trim, out=self.z_tip)
        return clipped


def _box_patterns() -> tuple:
    """The 26 non-trivial active sets of a 3-variable box, grouped by their free variables.

    Per group: (free indices, fixed indices, ix_ of gram[free, free], ix_ of gram[free, fixed],
    at_hi (n, n_fixed) bool: each fixed variable at its upper (True) or lower bound).
    """
    groups = []
    for n_free in (0, 1, 2):  # all three free is the unconstrained solution, tried first
        for free in itertools.combinations(range(3), n_free):
            fixed = tuple(i for i in range(3) if i not in free)
            at_hi = np.array(list(itertools.product((False, True), repeat=len(fixed))))
            groups.append(
                (
                    np.array(free, dtype=int),
                    np.array(fixed, dtype=int),
                    np.ix_(free, free),
                    np.ix_(free, fixed),
                    at_hi.reshape(-1, len(fixed)),
                )
            )
    return tuple(groups)


_BOX_PATTERNS = _box_patterns()


def _box_lstsq(a_mat: np.ndarray, b_vec: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """argmin |A x - b| subject to lo <= x <= hi, for 3 variables, exactly.

    The problem is a strictly convex QP (A invertible), so its solution is the best
    feasible candidate among the 27 active sets (each variable free, at lo or at hi);
    each candidate solves the normal equations M_FF x_F = c_F - M_FB x_B.  The
    candidates that share their free variables are solved together (one solve with
    several right-hand sides), which makes this ~10x faster than one solve per set.
    """
    x = np.linalg.solve(a_mat, b_vec)
    if np.all(x >= lo) and np.all(x <= hi):
        return x
    gram, rhs = a_mat.T @ a_mat, a_mat.T @ b_vec
    blocks = []
    for free, fixed, ix_ff, ix_fb, at_hi in _BOX_PATTERNS:
        xs = np.empty((at_hi.shape[0], 3))
        xs[:, fixed] = np.where(at_hi, hi[fixed], lo[fixed])
        if free.size:
            right = rhs[free][:, None] - gram[ix_fb] @ xs[:, fixed].T  # (n_free, n)
            xs[:, free] = np.linalg.solve(gram[ix_ff], right).T
        blocks.append(xs)
    candidates = np.vstack(blocks)
    inside = np.all((candidates >= lo) & (candidates <= hi), axis=1)
    residual = candidates[inside] @ a_mat.T - b_vec
    return candidates[inside][int(np.argmin(np.einsum("ij,ij->i", residual, residual)))]


class _SubMap:
    """One module's slice of a ChamberMap, for the feasibility projection."""

    def __init__(self, cmap: ChamberMap, i: int):
        self.cmap, self.i = cmap, i

    def pressures(self, s: np.ndarray) -> np.ndarray:
        return self.cmap.pressures(self._embed(s))[self.i]

    def jacobian(self, s: np.ndarray) -> np.ndarray:
        return self.cmap.pressure_jacobian(self._embed(s))[self.i]

    def _embed(self, s: np.ndarray) -> np.ndarray:
        full = np.zeros((self.cmap.rest_length.size, 3))
        full[:, 0] = self.cmap.rest_length
        full[self.i] = s
        return full

"""Constant-curvature controller: per-module targets [L, alpha, beta] -> chamber pressures.

Notation (per module i): the target state is the bending vector
s = [L, bx, by] = [L, beta cos(alpha), beta sin(alpha)] (smooth through beta = 0,
unlike alpha); p (3,) are the chamber pressures; y (3,) is the robot tip.

The pressure command at control instant n is

    p = P(s_ref + tau * ds_ref/dt) + p_grav(s_ref) + p_jam             feed-forward
        + G(s_ref) [ z_tip + z_int + k(v) (kp * e + kd * de/dt) ]      feedback
    e      = s_ref + z_tip - s_measured                                module-state error
    z_int += ki * dt * e              (back-calculation anti-windup while a chamber saturates)
    z_tip += ki_tip * dt * J^+ (y_ref - y_measured)                   tip correction

- P is the identified closed-form chamber map (``calibration.ChamberMap``) and
  G = dP/ds its Jacobian;
- tau is the Kelvin-Voigt time of the model (damping / stiffness), so the
  velocity term cancels the viscous lag of the silicone;
- p_grav is the static gravity load at the target shape (``statics``);
- J^+ is the damped pseudo-inverse of d y / d s (``kinematics.tip_jacobian``);
  the tip loop removes what module-level feedback cannot see (gravity bending a
  module away from constant curvature, discretisation, twist);
- k(v) is a jammed module's stiffness ratio and p_jam the feed-forward its locked shape needs
  (``jamming.JamLock``): the proportional and derivative terms act on a k(v) times stiffer
  module, while the integral and tip-trim terms keep their pressure when the stiffness changes
  and hold still while a module is locked, so jamming neither kicks the arm nor winds the
  integrators up against the lock: released, the module starts from the integrators it had.

With a pneumatic lag (chamber pressure q following the valve command u with time constant
tau_p, ``params.PneumaticParams``) the valve gets the command whose lagged pressure reaches p at
the end of the control period: u = (p - a q) / (1 - a), a = exp(-dt / tau_p), clipped to the
valve's range; q is the chamber pressure that a pressure sensor on each chamber reads.

The parts: ``feasibility`` moves infeasible targets into the limits (``feasibility="tip"``
or ``"module"``; ``strict=True`` raises instead), ``statics`` gives the gravity pressures
and the static stability, ``reference`` samples the trajectory at the control instants
with everything that depends on the reference alone, so that ``update``, the run-time
loop here, is a handful of small matrix-vector products.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from . import kinematics, reference
from .calibration import ChamberMap, load_or_identify
from .errors import InfeasibleTargetError, UserInputError
from .feasibility import FEASIBILITY_MODES, Limits, Projector
from .jamming import JamLock
from .params import DEFAULT
from .reference import Reference
from .robot import ArmLayout
from .statics import Statics

__all__ = [
    "FEASIBILITY_MODES",
    "ControllerGains",
    "Reference",
    "CCController",
    "InfeasibleTargetError",
]


# 1/s, the tip loop's integral gain per module count. 2: tuned with the other gains on the
# shipped arm (tests/tip_error_thresholds.json). 3: 6/s grows a 2 Hz oscillation (holding the
# imitation's t = 0.2 pose: tip error 4.7 -> 51 mm over 1-4 s); 3/s holds it to 0.15-0.24 mm,
# 1.5/s to 0.006 mm (docs/modules_and_recordings.md).  One module takes the 2-module value
# (a shorter chain, faster modes; not measured), longer arms the 3-module one.
KI_TIP_BY_MODULES = {1: 6.0, 2: 6.0, 3: 1.5}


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
    lag_compensation: bool = True  # invert the chambers' pneumatic lag (module docstring)

    @classmethod
    def for_modules(cls, n_modules: int) -> ControllerGains:
        """The default gains for an arm of ``n_modules``: ``ki_tip`` from ``KI_TIP_BY_MODULES``.

        The other gains act per module and carry over; the tip loop closes around the whole
        chain, whose slower bending modes make 6/s oscillate on three modules.
        """
        return cls(ki_tip=KI_TIP_BY_MODULES.get(n_modules, KI_TIP_BY_MODULES[3]))

    def validate(self) -> None:
        """Raise ``UserInputError`` naming the first gain outside its allowed range."""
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
                raise UserInputError(f"gain {name}={value} must be finite and >= 0")
        if not (np.isfinite(self.antiwindup_time) and self.antiwindup_time > 0):
            raise UserInputError(f"antiwindup_time={self.antiwindup_time} s must be > 0")
        if not (np.isfinite(self.control_period) and self.control_period > 0):
            raise UserInputError(f"control_period={self.control_period} s must be > 0")
        if not 0 <= self.pressure_margin < 0.5:
            raise UserInputError(f"pressure_margin={self.pressure_margin} must lie in [0, 0.5)")


class CCController:
    """Feed-forward + feedback pressure controller for one model."""

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        chamber_map: ChamberMap | None = None,
        gains: ControllerGains | None = None,
        strict: bool = False,
        max_elongation: float = DEFAULT.module.max_elongation,
        max_beta: float = DEFAULT.module.max_beta,
        feasibility: str = "tip",
    ):
        layout = ArmLayout(model)
        if gains is None:
            gains = ControllerGains.for_modules(layout.n_modules)
        gains.validate()
        if feasibility not in FEASIBILITY_MODES:
            raise UserInputError(
                f"feasibility={feasibility!r}; allowed: {', '.join(map(repr, FEASIBILITY_MODES))}"
            )
        self.feasibility = feasibility
        self.model = model
        self.layout = layout
        self.map = chamber_map if chamber_map is not None else load_or_identify(model)
        self.gains = gains
        self.strict = strict
        self.max_elongation, self.max_beta = max_elongation, max_beta
        self.statics = Statics(model, self.layout)
        gravity = self.statics.gravity_along if gains.gravity_feedforward else None
        self.limits = Limits.from_map(
            self.map,
            max_elongation=max_elongation,
            max_beta=max_beta,
            pressure_margin=gains.pressure_margin,
        )
        self.projector = Projector(
            self.map, self.limits, mode=feasibility, strict=strict, gravity=gravity
        )
        self.steps_per_control = max(1, int(round(gains.control_period / model.opt.timestep)))
        self.control_period = self.steps_per_control * model.opt.timestep
        # Kelvin-Voigt time of the chain: damping / stiffness of the joints
        stiff = model.jnt_stiffness[model.jnt_stiffness > 0]
        damp = model.dof_damping[model.jnt_dofadr[model.jnt_stiffness > 0]]
        self.tau = float(np.median(damp / stiff)) if gains.velocity_feedforward else 0.0
        self._blend = self.control_period / (gains.rate_filter + self.control_period)
        self.jamming = JamLock(self.layout)
        self._projected = None  # (key, feasible, moved) of the last make_feasible
        # the lag: the chambers' filter time constants, as the model has them
        tau_p = model.actuator_dynprm[self.layout.actuators, 0]  # (K, 3) s
        self._lag = np.where(tau_p > 0, np.exp(-self.control_period / np.maximum(tau_p, 1e-300)), 0)
        self.pneumatic_lag = bool((tau_p > 0).any()) and gains.lag_compensation
        self._lag_flat, self._lag_gain = self._lag.ravel(), (1.0 - self._lag).ravel()
        self._readout = None  # robot.Readout of the MjData that update last saw
        self._run_data = None  # run_data's
        self._trim = np.array([gains.tip_trim_length, gains.tip_trim_bend, gains.tip_trim_bend])
        self._trim_flat = np.tile(self._trim, self.layout.n_modules)
        self._neg_trim_flat = -self._trim_flat
        self._p_max = np.broadcast_to(self.map.max_pressure, (self.layout.n_modules, 3)).ravel()
        self.reset()

    # ---- the parts, for callers of the single controller object ------------------------
    def make_feasible(self, cc: np.ndarray) -> tuple[np.ndarray, int]:
        """Feasible targets for ``cc`` (T, K, 3) and how many module targets moved
        (``feasibility.Projector.make_feasible``).  The last answer is kept: a run projects its
        trajectory once, and the first samples of it (the settle's first target) come from
        that answer, which is exact: a sample's projection depends on no later sample."""
        cc = np.asarray(cc, dtype=float)
        known = self._projected
        if known is not None and known[0].shape[1:] == cc.shape[1:]:
            n = cc.shape[0]
            if n <= known[0].shape[0] and np.array_equal(known[0][:n], cc):
                return known[1][:n].copy(), int(known[2][:n].sum())
        feasible, moved = self.projector.make_feasible(cc)
        self._projected = (cc.copy(), feasible, self._moved_per_sample(cc, feasible))
        return feasible.copy(), moved

    @staticmethod
    def _moved_per_sample(cc: np.ndarray, feasible: np.ndarray) -> np.ndarray:
        """Module targets moved per sample (T,), as ``Projector.make_feasible`` counts them."""
        difference = kinematics.bending_vector(feasible) - kinematics.bending_vector(cc)
        return np.any(np.abs(difference) > 1e-12, axis=-1).sum(axis=-1)

    def gravity_pressures(self, cc: np.ndarray) -> np.ndarray:
        """Chamber pressures (K, 3) Pa that hold the static gravity load at shape ``cc``."""
        return self.statics.gravity_pressures(cc)

    def static_stability(self, cc: np.ndarray) -> float:
        """Smallest scaled static-stiffness eigenvalue at ``cc`` (K, 3) under the feed-forward
        pressures, clipped to [0, p_max]; negative: the pose cannot be held open loop."""
        pressures = self.map.pressures(kinematics.bending_vector(cc)) + self.gravity_pressures(cc)
        return self.statics.static_stability(cc, np.clip(pressures, 0, self.map.max_pressure))

    def prepare(
        self,
        times: np.ndarray,
        cc: np.ndarray,
        duration: float | None = None,
        *,
        start: np.ndarray | None = None,
        ramp_time: float | None = None,
        stiffness: np.ndarray | None = None,
    ) -> Reference:
        """Sample the trajectory (t (T,), cc (T, K, 3)) at the control instants.

        With ``start`` (the measured bending state (K, 3)), the reference blends from
        it into the trajectory by a minimum-jerk ramp of ``ramp_time`` seconds (default
        ``gains.ramp_time``), instead of asking for a step from wherever the arm is.
        ``stiffness`` (T, K) in [0, 1] is the jamming schedule (default: unjammed).
        """
        times, cc, duration = reference.validate_trajectory(
            times, cc, self.layout.n_modules, duration
        )
        if stiffness is not None:
            stiffness = reference.validate_stiffness(stiffness, times.size, self.layout.n_modules)
        ramp_time = self.gains.ramp_time if ramp_time is None else float(ramp_time)
        return reference.prepare(
            times,
            cc,
            duration,
            control_period=self.control_period,
            cmap=self.map,
            make_feasible=self.make_feasible,
            gravity_along=self.statics.gravity_along if self.gains.gravity_feedforward else None,
            tau=self.tau,
            tip_damping=self.gains.tip_damping,
            start=start,
            ramp_time=ramp_time,
            stiffness=stiffness,
        )

    # ---- run time --------------------------------------------------------------------
    def reset(self) -> None:
        """Zero the feedback state (integrators, tip trim, rate filter) and the counters, and
        forget the reference that ``update`` last bound (``_bind``)."""
        k3 = 3 * self.layout.n_modules
        # one buffer [z_tip | z_int | e | rate_f] (e: the update's module-state error), so that
        # z_tip + z_int + kp e - kd rate_f is one product with ``_mix``
        self._state = np.zeros(4 * k3)
        self._z_tip_flat, self._z_int_flat = self._state[:k3], self._state[k3 : 2 * k3]
        self._err, self._rate_f_flat = self._state[2 * k3 : 3 * k3], self._state[3 * k3 :]
        self.z_tip, self.z_int, self.rate_f = (
            v.reshape(-1, 3) for v in (self._z_tip_flat, self._z_int_flat, self._rate_f_flat)
        )
        eye = np.eye(k3)
        self._mix = np.hstack([eye, eye, self.gains.kp * eye, -self.gains.kd * eye])
        self._zeros = np.zeros(k3)
        self._plan = None
        self.saturated_updates = 0
        self.jamming.reset()

    def run_data(self) -> mujoco.MjData:
        """The MjData that runs of this controller step (``simulate.run_trajectory``): made
        once (~0.7 ms, a few % of a rollout's overhead) and reset by each run, which
        ``mj_resetData`` leaves as a new one (tested); a run keeps nothing of it."""
        if self._run_data is None:
            self._run_data = mujoco.MjData(self.model)
        return self._run_data

    def _bind(self, ref: Reference) -> tuple:
        """What ``update`` needs of ``ref`` beyond its rows, computed once for all its instants:
        the drive p_ff + kd G ds_ref/dt (M, 3K) (the feed-forward and the part of the feedback
        that the reference alone sets), the tip trim's gain ki_tip dt J^+ (M, 3K, 3), and
        whether the schedule jams any module at any instant.  ``update`` reads a reference
        as it was when first seen after a ``reset``."""
        g = self.gains
        drive = ref.p_ff_flat + g.kd * (ref.gain_block @ ref.rate_flat[:, :, None])[:, :, 0]
        trim_gain = (g.ki_tip * self.control_period) * ref.tip_pinv_flat
        self._plan = (ref, ref.times.size - 1, drive, trim_gain, bool(ref.stiffness.any()))
        return self._plan

    def update(self, data: mujoco.MjData, ref: Reference, n: int) -> np.ndarray:
        """The valve commands (K, 3) Pa at control instant ``n`` (clamped to the last one),
        written into ``data.ctrl`` with the jamming inputs; returns the commands.

        It runs at every control instant, so it works on flat (3K,) views of the (K, 3) states,
        the reference's block-diagonal matrices, the per-reference arrays of ``_bind`` and
        ``data``'s arrays fetched once per run (``robot.Readout``): a few matrix-vector
        products (``ndarray.dot``: ``@``'s numbers at less call overhead, ``Readout``); a run
        whose schedule never jams skips the jamming altogether."""
        plan = self._plan
        if plan is None or plan[0] is not ref:
            plan = self._bind(ref)
        _, last, drive, trim_gain, jams = plan
        n = min(n, last)
        g = self.gains
        dt = self.control_period
        read = self._readout
        if read is None or read.data is not data:
            read = self._readout = self.layout.readout(data)
        jam = self.jamming
        jamming, engaged = jams or jam.engaged, False
        if jamming:
            ratio, p_jam = jam.update(data, ref.stiffness[n], ref.p_elastic[n])
            engaged = jam.engaged  # a jammed module is k(v) times stiffer, and holds still
        z_tip, z_int, rate_f, err = self._z_tip_flat, self._z_int_flat, self._rate_f_flat, self._err
        tip_err = ref.tip[n] - read.tip()
        np.subtract(ref.bending_flat[n] + z_tip, read.bending(), out=err)
        # first-order low-pass on the measured rate: keeps the D term off the chain's
        # fast internal modes, which a 200 Hz zero-order hold would otherwise excite
        rate_f += self._blend * (read.rates() - rate_f)
        gain = ref.gain_block[n]
        if engaged:  # k(v) times the feedback, and the locked modules' extra load
            feedback = np.repeat(ratio, 3) * (g.kp * err + g.kd * (ref.rate_flat[n] - rate_f))
            pressures = ref.p_ff_flat[n] + p_jam.reshape(-1) + gain.dot(z_tip + z_int + feedback)
        else:  # the same: p_ff + G (z_tip + z_int + kp e + kd (ds_ref/dt - rate_f))
            pressures = drive[n] + gain.dot(self._mix.dot(self._state))
        clipped = np.minimum(np.maximum(pressures, self._zeros), self._p_max)  # np.clip, cheaper
        # a locked module's integrators hold still (all free: the products by 1 left out)
        free = np.repeat(~jam.locked, 3) if engaged else 1.0
        if clipped.tolist() != pressures.tolist():  # (clipped != pressures).any(), cheaper
            # back-calculation anti-windup: what the clip removed, mapped back to state
            # units, bleeds out of the integrator with time constant g.antiwindup_time
            excess = ref.gain_inv_block[n].dot(clipped - pressures)
            z_int += free * (dt * (g.ki * err + excess / g.antiwindup_time))
            self.saturated_updates += 1
        else:
            z_int += free * ((dt * g.ki) * err) if engaged else (dt * g.ki) * err  # exact
            if not engaged:  # the tip loop trims small residuals; its authority is bounded
                z_tip += trim_gain[n].dot(tip_err)
                np.maximum(z_tip, self._neg_trim_flat, out=z_tip)  # np.clip, cheaper
                np.minimum(z_tip, self._trim_flat, out=z_tip)
        valve = self._through_lag(read, clipped)
        read.ctrl[self.layout.chamber_ctrl] = valve
        if jamming:
            jam.write(read.ctrl)
        return valve.reshape(-1, 3)

    def _through_lag(self, read, pressures: np.ndarray) -> np.ndarray:
        """The valve commands (3K,) whose lagged chamber pressures reach ``pressures`` (3K,)
        (module docstring); the pressures themselves for an ideal actuator."""
        if not self.pneumatic_lag:
            return pressures
        valve = (pressures - self._lag_flat * read.chamber_pressures_flat()) / self._lag_gain
        return np.minimum(np.maximum(valve, self._zeros), self._p_max)  # np.clip, cheaper

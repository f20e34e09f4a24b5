"""Constant-curvature controller: per-module targets [L, alpha, beta] -> chamber pressures.

Notation (per module i): the target state is the bending vector
s = [L, bx, by] = [L, beta cos(alpha), beta sin(alpha)] (smooth through beta = 0,
unlike alpha); p (3,) are the chamber pressures; y (3,) is the robot tip.

The pressure command at control instant n is

    p = P(s_ref + tau * ds_ref/dt) + p_grav(s_ref) + p_dyn(s_ref) + p_jam    feed-forward
        + G(s_ref) [ s_trim + z_tip + z_int + k(v) (kp * e + kd * de/dt) ]  feedback
    e      = s_ref + s_trim + z_tip - s_measured                          module-state error
    z_int += ki * dt * e              (back-calculation anti-windup while a chamber saturates)
    z_tip += ki_tip * dt * J^+ (y_ref - y_measured)                   tip correction

- P is the identified closed-form chamber map (``calibration.ChamberMap``) and
  G = dP/ds its Jacobian;
- tau is the Kelvin-Voigt time of the model (damping / stiffness), so the
  velocity term cancels the viscous lag of the silicone;
- p_grav is the static gravity load at the target shape (``statics``), p_dyn the inertial
  load M(q) q'' + c(q, q') of the arm moving along the reference (``motion``), both through
  the same compliance-weighted fit;
- s_trim, the shape trim, moves the setpoint so that the tip rests on its target although the
  hanging chain bends off constant curvature (``motion.static_tips``; ``reference``);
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
loop (``feedback.FeedbackLoop``, a part the controller holds and builds from its gains, layout,
control period and chamber limits), is a handful of small matrix-vector products; ``gains``
holds the gains and their defaults.
"""

from __future__ import annotations

import mujoco
import numpy as np

from stiffflop_sim.choices import FEASIBILITY_MODES
from stiffflop_sim.control import reference
from stiffflop_sim.control.feasibility import Limits, Projector
from stiffflop_sim.control.feedback import FeedbackLoop
from stiffflop_sim.control.gains import ControllerGains
from stiffflop_sim.control.reference import Reference
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.kinematics import cc as kinematics
from stiffflop_sim.params import DEFAULT
from stiffflop_sim.physics.calibration import ChamberMap
from stiffflop_sim.physics.calibration_files import load_or_identify
from stiffflop_sim.physics.layout import ArmLayout, small_strain_stiffness
from stiffflop_sim.physics.model_folder import ModelFolder
from stiffflop_sim.physics.motion import MotionLoads
from stiffflop_sim.physics.statics import Statics

__all__ = [
    "CCController",
    "controller_for",
]


class CCController:
    """Feed-forward + feedback pressure controller for one model.

    ``chamber_map``: the identified map (default: the model's committed or cached calibration,
    ``calibration_files.load_or_identify``); ``gains`` (default:
    ``ControllerGains.for_arm``); ``max_elongation`` (fraction of the rest length L0) and
    ``max_beta`` (rad): the kinematic limits; ``feasibility``: ``"tip"`` or ``"module"``, how
    infeasible targets move (``strict``: they raise instead).

    It holds the parts (module docstring): the chamber map ``map``, ``limits`` and
    ``projector`` (feasibility), ``statics``, and ``feedback``, the run-time loop
    (``feedback.FeedbackLoop``) whose ``reset`` and ``update`` it forwards.  A run steps
    ``steps_per_control`` physics steps per control instant, ``control_period`` s apart;
    ``tau`` s is the Kelvin-Voigt time of the velocity feed-forward (0 without it).
    """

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
            gains = ControllerGains.for_arm(model)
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
        self.motion = MotionLoads(self.statics)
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
        joint_k = small_strain_stiffness(model)  # per dof: the fibres' on a non-linear law
        stiff = joint_k[joint_k > 0]
        damp = model.dof_damping[joint_k > 0]
        self.tau = float(np.median(damp / stiff)) if gains.velocity_feedforward else 0.0
        # (key, feasible, moved) of the last make_feasible, or of each of the last
        # make_feasible_many's trajectories
        self._projected: list[tuple] = []
        self._run_data = None  # run_data's
        self.feedback = FeedbackLoop(
            layout,
            gains,
            control_period=self.control_period,
            max_pressure=self.map.max_pressure,
            # the lag: the chambers' filter time constants, as the model has them
            chamber_lag=model.actuator_dynprm[layout.actuators, 0],  # (K, 3) s
            # the valves' dead time, as the model has it, in whole control periods
            delay_updates=int(round(layout.transport_delay / self.control_period)),
        )

    # ---- the run-time loop (``feedback.FeedbackLoop``) ---------------------------------
    def reset(self) -> None:
        """Zero the feedback state and counters before a run (``FeedbackLoop.reset``)."""
        self.feedback.reset()

    def update(self, data: mujoco.MjData, ref: Reference, n: int) -> np.ndarray:
        """The valve commands (K, 3) Pa at control instant ``n`` of ``ref``, written into
        ``data.ctrl`` (``FeedbackLoop.update``)."""
        return self.feedback.update(data, ref, n)

    @property
    def saturated_updates(self) -> int:
        """How many updates since the last ``reset`` had their command clipped to the valves'
        range (``FeedbackLoop.saturated_updates``); a run may set it back to 0."""
        return self.feedback.saturated_updates

    @saturated_updates.setter
    def saturated_updates(self, value: int) -> None:
        self.feedback.saturated_updates = value

    def run_data(self) -> mujoco.MjData:
        """The MjData that runs of this controller step (``run.simulate.run``): made
        once (~0.7 ms, a few % of a rollout's overhead) and reset by each run, which
        ``mj_resetData`` leaves as a new one (tested); a run keeps nothing of it."""
        if self._run_data is None:
            self._run_data = mujoco.MjData(self.model)
        return self._run_data

    # ---- the parts, for callers of the single controller object ------------------------
    def make_feasible(self, cc: np.ndarray) -> tuple[np.ndarray, int]:
        """Feasible targets for ``cc`` (T, K, 3) and how many module targets moved
        (``feasibility.Projector.make_feasible``).  The last answer is kept (or the last
        ``make_feasible_many``'s answers): a run projects its trajectory once, and the first
        samples of it (the settle's first target) come from that answer, which is exact: a
        sample's projection depends on no later sample (but for the route of the gravity
        load, which a trajectory of more samples may take: ``statics.VECTORISED_POSES``).
        The answer a run used last is looked at first, so that the settle's first target is
        its own trajectory's, whatever other trajectory of the batch starts there too."""
        cc = np.asarray(cc, dtype=float)
        n = cc.shape[0]
        for k, known in enumerate(self._projected):
            if known[0].shape[1:] == cc.shape[1:] and n <= known[0].shape[0]:
                if np.array_equal(known[0][:n], cc):
                    self._projected.insert(0, self._projected.pop(k))  # used last: first
                    return known[1][:n].copy(), int(known[2][:n].sum())
        feasible, moved = self.projector.make_feasible(cc)
        self._projected = [(cc.copy(), feasible, self._moved_per_sample(cc, feasible))]
        return feasible.copy(), moved

    def make_feasible_many(self, ccs) -> None:
        """Project the trajectories ``ccs`` (each (T_i, K, 3)) of a batch of runs together
        (``feasibility.Projector.make_feasible_many``: each trajectory's numbers to the bit)
        and keep every answer, for each run's own ``make_feasible`` to find.  In strict mode
        nothing is projected ahead: a trajectory that is refused is its own run's error."""
        if self.projector.strict:
            return
        ccs = [np.array(cc, dtype=float) for cc in ccs]
        answers = self.projector.make_feasible_many(ccs)
        self._projected = [
            (cc, feasible, self._moved_per_sample(cc, feasible))
            for cc, (feasible, _) in zip(ccs, answers, strict=True)
        ]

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
        settings = reference.ReferenceSettings(
            control_period=self.control_period,
            cmap=self.map,
            make_feasible=self.make_feasible,
            gravity_along=self.statics.gravity_along if self.gains.gravity_feedforward else None,
            tau=self.tau,
            tip_damping=self.gains.tip_damping,
            inertia_along=self.motion.inertia_along if self.gains.inertial_feedforward else None,
            static_tips=self.motion.static_tips if self.gains.shape_feedforward else None,
        )
        return reference.prepare(
            times, cc, duration, settings, start=start, ramp_time=ramp_time, stiffness=stiffness
        )


def controller_for(model: mujoco.MjModel, path, **options) -> CCController:
    """The ``CCController`` of the arm loaded from the scene file ``path``: where the file lies in
    a user's model folder (``ModelFolder.of_scene``: one with a ``params.toml``), with the
    folder's chamber map while it matches the model and the workspace limits of its
    ``params.toml``; ``options`` are the controller's other arguments (they win over the
    folder's). ``path`` None: the plain ``CCController``."""
    folder = None if path is None else ModelFolder.of_scene(path)
    if folder is not None:
        options.setdefault("chamber_map", folder.chamber_map(model))
        options.setdefault("max_elongation", folder.params.module.max_elongation)
        options.setdefault("max_beta", folder.params.module.max_beta)
    return CCController(model, **options)

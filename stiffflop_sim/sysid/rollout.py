"""The open-loop rollout of one experiment: its inputs on the plain physics, the tip it predicts.

- The arm starts at the model's ``home`` keyframe (straight, at rest, unpressurised) at the
  experiment's first time t[0]: a recording should begin with the arm at rest there.
- At every physics step (time tau), the chamber actuators' ctrl is the commanded pressure at
  tau - ``pneumatic.delay``, interpolated linearly between samples (the first sample held
  before t[0], the last after the end); the pneumatic lag (``pneumatic.tau``) is the model's.
- The stiffening input v (interpolated the same way, no delay) drives the jamming actuators
  through ``control.jamming.JamLock``, as the controller does: a module locks the shape it
  holds when its v first rises above 0 and is released at v = 0.
- The tip load goes to the ``tip_force_{x,y,z}`` actuators.
- The predicted tip is site ``m{K}_tip`` in the frame of site ``m1_base``, sampled at the
  experiment's times (linear between physics steps).
- The model is ``fit_model(params)``: the scene of ``build_model``, its parameters at full
  precision.

No randomness and no state outside the call: the same parameters give the same path, bit for
bit, in any process.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from stiffflop_sim.control.jamming import JamLock
from stiffflop_sim.errors import SimulationUnstableError
from stiffflop_sim.model.generator import build_model, build_robot_spec
from stiffflop_sim.params import RobotParams
from stiffflop_sim.physics.layout import ArmLayout
from stiffflop_sim.sysid.data import Experiment

__all__ = ["fit_model", "predicted_tip", "step_inputs"]

# the arrays the fitted parameters set (E, damping time, tau, k_max), copied at full precision
_JOINT_ARRAYS = ("jnt_stiffness",)
_ACTUATOR_ARRAYS = ("actuator_gainprm", "actuator_biasprm", "actuator_dynprm", "actuator_ctrlrange")


def fit_model(params: RobotParams) -> mujoco.MjModel:
    """``build_model(params)`` with the arm's stiffness, damping and actuator parameters at
    full double precision.  The scene compiles the arm from its MJCF text, which MuJoCo writes
    with 6 significant digits: a parameter changed by less than 1e-6 of itself (the fit's
    finite-difference step) would not change the model at all, and the Jacobian would be zero.
    So those arrays are copied, by name, from the arm's ``MjSpec`` compiled in memory; they
    agree with the text's to its 6 digits (checked)."""
    model = build_model(params)
    arm = build_robot_spec(params).compile()
    for obj, arrays, count in (
        (mujoco.mjtObj.mjOBJ_JOINT, _JOINT_ARRAYS, arm.njnt),
        (mujoco.mjtObj.mjOBJ_ACTUATOR, _ACTUATOR_ARRAYS, arm.nu),
    ):
        names = [mujoco.mj_id2name(arm, obj, i) for i in range(count)]
        ids = np.array([mujoco.mj_name2id(model, obj, name) for name in names])
        for name in arrays:
            precise, rounded = getattr(arm, name), getattr(model, name)
            np.testing.assert_allclose(rounded[ids], precise, rtol=1e-5, atol=1e-12)
            rounded[ids] = precise
        if obj == mujoco.mjtObj.mjOBJ_JOINT:
            model.dof_damping[model.jnt_dofadr[ids]] = arm.dof_damping[arm.jnt_dofadr]
    return model


def step_inputs(exp: Experiment, timestep: float, delay: float) -> dict:
    """Per physics step k (time t[0] + k timestep, k = 0..n): the chambers' ctrl (n+1, 3K), and
    v (n+1, K) and the tip load (n+1, 3) where the experiment has them."""
    n = max(1, math.ceil((exp.t[-1] - exp.t[0]) / timestep - 1e-9))
    tau = exp.t[0] + timestep * np.arange(n + 1)

    def at(times, values):
        flat = values.reshape(values.shape[0], -1)
        return np.stack([np.interp(times, exp.t, column) for column in flat.T], axis=1)

    return {
        "times": tau - exp.t[0],
        "pressure": at(tau - delay, exp.pressure),
        "stiffening": None if exp.stiffening is None else at(tau, exp.stiffening),
        "tip_force": None if exp.tip_force is None else at(tau, exp.tip_force),
    }


def predicted_tip(params: RobotParams, exp: Experiment, model: mujoco.MjModel | None = None):
    """(T, 3) m: the tip ``params``' arm reaches under ``exp``'s inputs, at ``exp.t``
    (module docstring).  ``model``: ``fit_model(params)`` when the caller has it."""
    model = fit_model(params) if model is None else model
    layout = ArmLayout(model)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(
        model, data, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    )
    mujoco.mj_forward(model, data)
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "m1_base")
    inputs = step_inputs(exp, model.opt.timestep, params.pneumatic.delay)
    pressure, v, load = inputs["pressure"], inputs["stiffening"], inputs["tip_force"]
    jam = JamLock(layout) if v is not None and v.any() else None
    no_feedforward = np.zeros((layout.n_modules, 3))
    ctrl, site_xpos, chambers = data.ctrl, data.site_xpos, layout.chamber_ctrl
    tip_site, force_ctrl = layout.tip_site, layout.tip_force_ctrl
    rk4 = model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    tips = np.empty((pressure.shape[0], 3))
    for k in range(pressure.shape[0]):
        ctrl[chambers] = pressure[k]
        if jam is not None:
            jam.update(data.qpos, v[k], no_feedforward)
            jam.write(ctrl)
        if load is not None:
            ctrl[force_ctrl] = load[k]
        if rk4:  # its later stages overwrite the frames of the step's first pass
            mujoco.mj_kinematics(model, data)
        mujoco.mj_step(model, data)
        tips[k] = site_xpos[tip_site]  # from the step's first pass: the state at step k
    if not np.isfinite(tips).all() or not np.isfinite(data.qpos).all():
        raise SimulationUnstableError(f"the rollout of {exp.name} went unstable")
    origin = data.site_xpos[base]
    rot = data.site_xmat[base].reshape(3, 3)  # the mount is fixed: one frame for the run
    local = (tips - origin) @ rot
    times = exp.t - exp.t[0]
    return np.stack([np.interp(times, inputs["times"], local[:, a]) for a in range(3)], axis=1)

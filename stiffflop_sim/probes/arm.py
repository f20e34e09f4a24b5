"""Physical probes of the arm: the measurements behind the jamming, lag and contact figures.

Each probe runs the physics and returns numbers; ``scripts/physics_study.py`` prints them as
the model's figures, and the tests assert them against the model's own documented values.

- ``hold_pose``: the controller brings the arm to a target and holds it (the pre-load).
- ``tip_deflection``: from a held pose, the chamber pressures are frozen at their pre-load
  values, the module jammed at v (locked in the held shape), and a lateral tip force applied;
  returns the static tip displacement.  Jamming scales the elastic stiffness by k(v); gravity's
  pendulum stiffness of the hanging arm and the chambers' pre-load do not jam, so with gravity
  on the deflection ratio is below k(v) (``gravity=False`` isolates the structure).
- ``shape_lock``: bend, jam, release the chamber pressures: the fraction of the bend kept,
  against 1 - 1/k_max for a linear chain.
- ``chamber_step``: a chamber's force after a step of its valve command: the 63 % time is the
  lag's tau_p.
- ``tissue_pushback``: in the tissue scene, from a held press, the pressures frozen and the
  arm jammed at ratio k (locked in the pressing shape), the tissue is pushed up against the
  tip until the contact force has risen by a given amount; returns how far the tip was pushed
  back.  The straight pressing arm is loaded along its axis, where neither the chamber forces
  (constant forces along the chambers) nor gravity add stiffness, so jamming divides the
  push-back by k(v).
"""

from __future__ import annotations

import copy
import dataclasses

import mujoco
import numpy as np

from stiffflop_sim.control.controller import CCController
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.physics.layout import ArmLayout

__all__ = [
    "HeldPose",
    "PushBack",
    "chamber_step",
    "hold_pose",
    "shape_lock",
    "tip_deflection",
    "tissue_pushback",
]

STATIC_TIME = 3.0  # s of simulation for a static answer: >30 Kelvin-Voigt times of the arm
# Integral time of the loop that sets the push on the tissue (``tissue_pushback``).  The contact
# force follows the push quasi-statically (the arm's axial mode is ~15 Hz, the tissue surface's
# ~50 Hz), so a 0.1 s loop is far slower than both and settles in well under STATIC_TIME.
PUSH_TIME = 0.1  # s


@dataclasses.dataclass
class HeldPose:
    """A pose the controller holds: the state (qpos, qvel, act) and the ctrl it applied."""

    qpos: np.ndarray
    qvel: np.ndarray
    act: np.ndarray
    ctrl: np.ndarray
    tip: np.ndarray  # (3,) m, base frame


def _model(model: mujoco.MjModel, gravity: bool) -> mujoco.MjModel:
    work = copy.deepcopy(model)
    if not gravity:
        work.opt.gravity[:] = 0.0
    return work


def hold_pose(model: mujoco.MjModel, cc: np.ndarray, *, hold: float = 2.5, controller=None):
    """The controller's steady hold of target ``cc`` (K, 3) from the home keyframe."""
    ctl = controller or CCController(model)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    ctl.reset()
    ref = ctl.prepare(
        np.zeros(1), np.asarray(cc, float)[None], hold, start=ctl.layout.bending_states(data)
    )
    for n in range(int(round(hold / ctl.control_period))):
        ctl.update(data, ref, n)
        mujoco.mj_step(model, data, nstep=ctl.steps_per_control)
    mujoco.mj_forward(model, data)
    return HeldPose(
        data.qpos.copy(),
        data.qvel.copy(),
        data.act.copy(),
        data.ctrl.copy(),
        ctl.layout.tip_position(data),
    )


def _start(model: mujoco.MjModel, pose: HeldPose) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:], data.act[:] = pose.qpos, 0.0, pose.act
    data.ctrl[:] = pose.ctrl
    mujoco.mj_forward(model, data)
    return data


def _jam(layout: ArmLayout, data: mujoco.MjData, modules, ratio: float) -> None:
    """Lock ``modules`` in their present shape at stiffness ratio ``ratio`` (ctrl only)."""
    for i in modules:
        u = ratio - 1.0
        data.ctrl[layout.jam_gain[i]] = u
        data.ctrl[layout.jam_hold[i]] = u * data.qpos[layout.jam_qpos[i]]


def tip_deflection(
    model: mujoco.MjModel,
    pose: HeldPose,
    force: np.ndarray,
    ratio: float = 1.0,
    *,
    gravity: bool = True,
    seconds: float = STATIC_TIME,
) -> np.ndarray:
    """Static tip displacement (3,) m, base frame, under tip ``force`` (3,) N (base frame)
    with the pressures held and every module jammed at stiffness ratio ``ratio``."""
    work = _model(model, gravity)
    layout = ArmLayout(work)
    steps = int(round(seconds / work.opt.timestep))

    def settle(load) -> np.ndarray:
        data = _start(work, pose)
        _jam(layout, data, range(layout.n_modules), ratio)
        data.ctrl[layout.tip_force_ctrl] = load
        mujoco.mj_step(work, data, nstep=steps)
        mujoco.mj_kinematics(work, data)
        return layout.tip_position(data)

    # the unloaded reference from the same start: it removes what gravity alone does when the
    # pressures are frozen (nothing, for a held pose with gravity on; a relaxation without)
    return settle(np.asarray(force, float)) - settle(np.zeros(3))


def shape_lock(
    model: mujoco.MjModel,
    pose: HeldPose,
    module: int,
    ratio: float,
    *,
    gravity: bool = False,
    seconds: float = STATIC_TIME,
) -> float:
    """Fraction of ``module``'s bend angle kept when, jammed at ``ratio`` in the held pose, its
    chamber pressures are released (valve commands to 0)."""
    work = _model(model, gravity)
    layout = ArmLayout(work)
    data = _start(work, pose)
    before = layout.module_states(data)[module, 2]
    _jam(layout, data, [module], ratio)
    data.ctrl[layout.actuators[module]] = 0.0
    mujoco.mj_step(work, data, nstep=int(round(seconds / work.opt.timestep)))
    mujoco.mj_kinematics(work, data)
    return float(layout.module_states(data)[module, 2] / before)


def chamber_step(model: mujoco.MjModel, pressure: float, *, seconds: float = 0.5):
    """Times (s) and chamber 0 force (N) of module 1 after its valve command steps to
    ``pressure`` at t = 0 (gravity off, the arm otherwise at rest)."""
    work = _model(model, gravity=False)
    layout = ArmLayout(work)
    data = mujoco.MjData(work)
    actuator = int(layout.actuators[0, 0])
    data.ctrl[actuator] = pressure
    n = int(round(seconds / work.opt.timestep))
    force = np.empty(n)
    for k in range(n):
        mujoco.mj_step(work, data)
        force[k] = data.actuator_force[actuator]
    return work.opt.timestep * np.arange(1, n + 1), force


@dataclasses.dataclass
class PushBack:
    """One push of the tissue against the held tip (``tissue_pushback``)."""

    tissue_force: float  # N, the extra upward force on the tissue body that the loop found
    contact_rise: float  # N, how much the contact force (world z, up on the arm) rose
    tip_shift: np.ndarray  # (3,) m, base frame: the tip's displacement from the unpushed state
    tip: np.ndarray  # (3,) m, base frame: the pushed tip


def tissue_pushback(
    model: mujoco.MjModel,
    pose: HeldPose,
    rises,
    ratio: float = 1.0,
    *,
    seconds: float = STATIC_TIME,
) -> list[PushBack]:
    """Push the tissue of the tissue scene up against the tip of the held ``pose``.

    The pressures are frozen at the pose's valve commands and every module jammed at stiffness
    ratio ``ratio`` (locked in the pressing shape).  For each contact-force rise in ``rises``
    (N), an upward force on the ``tissue`` body is set by an integral loop (``PUSH_TIME``) until
    the contact force has risen by that much; the tip shift is measured against the same start
    settled without the push (as in ``tip_deflection``).
    """
    layout = ArmLayout(model)
    if layout.contact_sensor is None:
        raise UserInputError("tissue_pushback needs the tissue scene (sensor tip_contact_force)")
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "tissue")
    spc = max(1, int(round(0.005 / model.opt.timestep)))  # the loop runs at 200 Hz
    dt = spc * model.opt.timestep
    n_updates = int(round(seconds / dt))

    def settle(rise: float | None, reference: float):
        data = _start(model, pose)
        _jam(layout, data, range(layout.n_modules), ratio)
        push = 0.0
        for _ in range(n_updates):
            if rise is not None:
                # contact force rise error -> push rate: integral control of the contact force
                measured = data.sensordata[layout.contact_sensor][2] - reference
                push += (dt / PUSH_TIME) * (rise - measured)
                data.xfrc_applied[body, 2] = push
            mujoco.mj_step(model, data, nstep=spc)
        mujoco.mj_forward(model, data)
        return push, data.sensordata[layout.contact_sensor][2], layout.tip_position(data)

    _, force0, tip0 = settle(None, 0.0)
    out = []
    for rise in rises:
        push, force, tip = settle(float(rise), force0)
        out.append(PushBack(push, float(force - force0), tip - tip0, tip))
    return out

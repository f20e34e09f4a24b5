"""Read-outs of the STIFF-FLOP arm from any compiled model that follows the naming scheme.

``ArmLayout(model)`` finds the modules, joints, sites and actuators by name
(``m{i}_link{j}``, ``m{i}_j{j}_axial``, ``m{i}_base``, ``m{i}_tip``,
``m{i}_chamber{k}``), so the committed ``scene.xml`` loaded with plain MuJoCo
works as well as a model built in memory from ``RobotParams``.

Measured module state, following the paper's retargeting formulas:

- alpha, beta from the module's base and tip frames, R = R_base^T R_tip,
  alpha = atan2(R_23, R_13), beta = arccos(R_33);
- L as the arc length of the module's backbone polygon, L0 + sum of its slides.

All positions are in the robot's base frame (site ``base`` on the mount), in
which a module at rest lies along +z.
"""

from __future__ import annotations

import hashlib

import mujoco
import numpy as np

from stiffflop_sim.errors import UserInputError
from stiffflop_sim.kinematics import cc as kinematics
from stiffflop_sim.model.actuators import DELAY_NUMERIC, JOINT_KINDS, TIP_FORCE
from stiffflop_sim.physics.readout import Readout

__all__ = ["ArmLayout", "model_fingerprint", "small_strain_stiffness"]


def small_strain_stiffness(model: mujoco.MjModel) -> np.ndarray:
    """(nv,) the linear (small-strain) stiffness of every dof: the joint's own, plus what the
    fixed tendons with a spring give it, sum over tendons of k_t c^2 (c the joint's coefficient
    in the tendon).  The linear arm: ``jnt_stiffness``; the neo-Hookean arm
    (``model/fibres.py``): the fibres' linear terms, the same E A_m / l and E I / l."""
    stiffness = model.jnt_stiffness[model.dof_jntid].astype(float)
    for tendon in np.flatnonzero(model.tendon_stiffness > 0):
        start, count = model.tendon_adr[tendon], model.tendon_num[tendon]
        for w in range(start, start + count):
            if model.wrap_type[w] == mujoco.mjtWrap.mjWRAP_JOINT:
                dof = model.jnt_dofadr[model.wrap_objid[w]]
                stiffness[dof] += model.tendon_stiffness[tendon] * model.wrap_prm[w] ** 2
    return stiffness


def model_fingerprint(model: mujoco.MjModel) -> str:
    """sha256 over the arrays that define the arm's statics (not its visuals, not its scene).

    Only the arm counts: the bodies under ``mount``, their joints and sites, the chamber
    actuators and tendons, and the timestep, gravity and integrator.  So the same arm in
    another scene (``tissue.xml``) shares the calibration of ``scene.xml``.
    """
    mount = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "mount")
    bodies = np.flatnonzero(_in_subtree(model, mount))
    joints = np.flatnonzero(np.isin(model.jnt_bodyid, bodies))
    dofs = np.flatnonzero(np.isin(model.dof_bodyid, bodies))
    sites = np.flatnonzero(np.isin(model.site_bodyid, bodies))
    chambers = np.flatnonzero(model.actuator_trntype == mujoco.mjtTrn.mjTRN_TENDON)
    digest = hashlib.sha256()
    for name, index in (
        ("body_pos", bodies),
        ("body_quat", bodies),
        ("body_mass", bodies),
        ("body_inertia", bodies),
        ("body_ipos", bodies),
        ("jnt_type", joints),
        ("jnt_axis", joints),
        ("jnt_stiffness", joints),
        ("dof_damping", dofs),
        ("dof_armature", dofs),
        ("site_pos", sites),
        ("actuator_gear", chambers),
        ("actuator_ctrlrange", chambers),
    ):
        digest.update(np.ascontiguousarray(getattr(model, name)[index]).tobytes())
    digest.update(np.ascontiguousarray(model.wrap_objid).tobytes())
    springs = np.flatnonzero(model.tendon_stiffness != 0)
    if springs.size:  # the fibres of a non-linear law (model/fibres.py); none on the linear arm
        for name in ("tendon_stiffness", "tendon_stiffnesspoly"):
            digest.update(np.ascontiguousarray(getattr(model, name)[springs]).tobytes())
    digest.update(
        np.array([model.opt.timestep, *model.opt.gravity, model.opt.integrator]).tobytes()
    )
    return digest.hexdigest()


def _in_subtree(model: mujoco.MjModel, root: int) -> np.ndarray:
    """(nbody,) bool: the body ``root`` and its descendants (parents precede children)."""
    inside = np.zeros(model.nbody, dtype=bool)
    if root < 0:
        return inside
    inside[root] = True
    for body in range(root + 1, model.nbody):
        inside[body] = inside[model.body_parentid[body]]
    return inside


class ArmLayout:
    """Indices and geometry of the arm inside ``model``."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model

        def find(obj, name):
            return mujoco.mj_name2id(model, obj, name)

        n_modules = 0
        while find(mujoco.mjtObj.mjOBJ_ACTUATOR, f"m{n_modules + 1}_chamber0") >= 0:
            n_modules += 1
        if n_modules == 0:
            raise UserInputError(
                "model has no actuator named 'm1_chamber0': not a STIFF-FLOP model"
            )
        n_seg = 0
        while find(mujoco.mjtObj.mjOBJ_JOINT, f"m1_j{n_seg}_axial") >= 0:
            n_seg += 1
        self.n_modules, self.segments_per_module = n_modules, n_seg
        self.base_site = find(mujoco.mjtObj.mjOBJ_SITE, "base")
        self.module_base_sites = np.array(
            [find(mujoco.mjtObj.mjOBJ_SITE, f"m{i}_base") for i in range(1, n_modules + 1)]
        )
        self.module_tip_sites = np.array(
            [find(mujoco.mjtObj.mjOBJ_SITE, f"m{i}_tip") for i in range(1, n_modules + 1)]
        )
        self.tip_site = int(self.module_tip_sites[-1])
        self.slide_qpos = np.array(
            [
                [
                    model.jnt_qposadr[find(mujoco.mjtObj.mjOBJ_JOINT, f"m{i}_j{j}_axial")]
                    for j in range(n_seg)
                ]
                for i in range(1, n_modules + 1)
            ]
        )

        def joint_ids(kind):
            return np.array(
                [
                    [find(mujoco.mjtObj.mjOBJ_JOINT, f"m{i}_j{j}_{kind}") for j in range(n_seg)]
                    for i in range(1, n_modules + 1)
                ]
            )

        slide_ids, bend_x_ids, bend_y_ids = (joint_ids(k) for k in ("axial", "bend_x", "bend_y"))
        self.slide_dof = model.jnt_dofadr[slide_ids]  # (K, N)
        self.bend_x_dof = model.jnt_dofadr[bend_x_ids]
        self.bend_y_dof = model.jnt_dofadr[bend_y_ids]
        self.bend_x_qpos = model.jnt_qposadr[bend_x_ids]
        self.bend_y_qpos = model.jnt_qposadr[bend_y_ids]
        # hinge order within each joint group (the generator alternates x-y and y-x)
        self.x_before_y = bend_x_ids < bend_y_ids
        self.actuators = np.array(
            [
                [find(mujoco.mjtObj.mjOBJ_ACTUATOR, f"m{i}_chamber{k}") for k in range(3)]
                for i in range(1, n_modules + 1)
            ]
        )
        if (self.actuators < 0).any() or (self.module_tip_sites < 0).any():
            raise UserInputError("model is missing chamber actuators or m{i}_tip sites")
        self.chamber_act = model.actuator_actadr[self.actuators]  # (K, 3) into data.act
        if (self.chamber_act < 0).any():
            raise UserInputError("model's chamber actuators have no pressure state (dyntype)")
        # chamber geometry, read back from the model (gear = area, site = radius/angle)
        self.chamber_area = model.actuator_gear[self.actuators, 0]  # (K, 3) m^2
        self.max_pressure = model.actuator_ctrlrange[self.actuators, 1]  # (K, 3) Pa
        site_xy = np.array(
            [
                [
                    model.site_pos[find(mujoco.mjtObj.mjOBJ_SITE, f"m{i}_base_c{k}")][:2]
                    for k in range(3)
                ]
                for i in range(1, n_modules + 1)
            ]
        )
        self.chamber_offset = np.linalg.norm(site_xy, axis=-1)  # (K, 3) m
        self.chamber_angle = np.arctan2(site_xy[..., 1], site_xy[..., 0])  # (K, 3) rad
        # rest length: base-to-tip distance of each module in the reference pose
        scratch = mujoco.MjData(model)
        mujoco.mj_kinematics(model, scratch)
        self.rest_length = np.linalg.norm(
            scratch.site_xpos[self.module_tip_sites] - scratch.site_xpos[self.module_base_sites],
            axis=-1,
        )  # (K,) m
        # index arrays for the per-update read-outs
        self._frame_sites = np.concatenate([self.module_base_sites, self.module_tip_sites])
        self._rate_dofs = np.stack(
            [self.slide_dof, self.bend_y_dof, self.bend_x_dof], axis=1
        )  # (K, 3, N): slide, bend_y, bend_x
        self._rate_sign = np.array([1.0, 1.0, -1.0])
        # ctrl[chamber_ctrl] = pressures.ravel(): the chambers' entries of the ctrl vector
        self.chamber_ctrl = self.actuators.ravel()
        self.nu = model.nu
        # the valves' dead time (s): the model's numeric ``pneumatic_delay``, 0 where it has none
        delay = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, DELAY_NUMERIC)
        self.transport_delay = (
            float(model.numeric_data[model.numeric_adr[delay]]) if delay >= 0 else 0.0
        )
        self._find_jamming(model, find, n_modules, n_seg)
        tip = [find(mujoco.mjtObj.mjOBJ_ACTUATOR, name) for name in TIP_FORCE]
        self.tip_force_ctrl = np.array(tip) if min(tip) >= 0 else None  # (3,) or None
        contact = find(mujoco.mjtObj.mjOBJ_SENSOR, "tip_contact_force")
        self.contact_sensor = (
            None if contact < 0 else slice(model.sensor_adr[contact], model.sensor_adr[contact] + 3)
        )

    def _find_jamming(self, model, find, n_modules: int, n_seg: int) -> None:
        """The jamming actuators of every joint, per module (``actuators.py``), or None."""
        gain, hold, qpos = [], [], []
        for i in range(1, n_modules + 1):
            names = [f"m{i}_j{j}_{kind}" for j in range(n_seg) for kind in JOINT_KINDS]
            gain.append([find(mujoco.mjtObj.mjOBJ_ACTUATOR, f"{n}_jam") for n in names])
            hold.append([find(mujoco.mjtObj.mjOBJ_ACTUATOR, f"{n}_jamhold") for n in names])
            qpos.append([model.jnt_qposadr[find(mujoco.mjtObj.mjOBJ_JOINT, n)] for n in names])
        gain, hold = np.array(gain), np.array(hold)
        if (gain < 0).any() or (hold < 0).any():
            self.jam_gain = self.jam_hold = self.jam_qpos = None
            self.max_stiffness_ratio = 1.0
            return
        self.jam_gain, self.jam_hold = gain, hold  # (K, 3N) actuator ids
        self.jam_qpos = np.array(qpos)  # (K, 3N) qpos address of each jammed joint
        self.max_stiffness_ratio = float(1.0 + model.actuator_ctrlrange[gain[0, 0], 1])

    @property
    def has_jamming(self) -> bool:
        return self.jam_gain is not None

    # ---- read-outs -------------------------------------------------------------------
    def base_frame(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        return data.site_xpos[self.base_site], data.site_xmat[self.base_site].reshape(3, 3)

    def tip_position(self, data: mujoco.MjData) -> np.ndarray:
        """Robot tip (site ``m{K}_tip``) in the base frame, (3,) m."""
        origin, rot = self.base_frame(data)
        return rot.T @ (data.site_xpos[self.tip_site] - origin)

    def module_tip_positions(self, data: mujoco.MjData) -> np.ndarray:
        """Every module's tip in the base frame, (K, 3) m."""
        origin, rot = self.base_frame(data)
        return (data.site_xpos[self.module_tip_sites] - origin) @ rot

    def module_lengths(self, data: mujoco.MjData) -> np.ndarray:
        """Backbone arc length per module, L0 + sum of slides, (K,) m."""
        return self.rest_length + data.qpos[self.slide_qpos].sum(axis=-1)

    def module_states(self, data: mujoco.MjData) -> np.ndarray:
        """Measured [L, alpha, beta] per module, (K, 3)."""
        r_base = data.site_xmat[self.module_base_sites].reshape(-1, 3, 3)
        r_tip = data.site_xmat[self.module_tip_sites].reshape(-1, 3, 3)
        r_rel = np.swapaxes(r_base, -1, -2) @ r_tip
        return kinematics.cc_from_rotation(r_rel, self.module_lengths(data))

    def bending_states(self, data: mujoco.MjData) -> np.ndarray:
        """Measured [L, beta cos(alpha), beta sin(alpha)] per module, (K, 3).

        With c = R_base^T R_tip e3 (the tip tangent in the module base frame),
        beta = atan2(|c_xy|, c_z) and [bx, by] = beta * c_xy / |c_xy|: the same
        angles as ``module_states``, smooth through beta = 0.
        """
        return self.bending_from(data.qpos, data.site_xmat)

    def bending_from(self, qpos: np.ndarray, site_xmat: np.ndarray) -> np.ndarray:
        """``bending_states`` from the arrays ``data.qpos`` and ``data.site_xmat``: it runs on
        every control update (``Readout``), so it is written for few numpy calls."""
        frames = site_xmat[self._frame_sites].reshape(2, self.n_modules, 3, 3)
        # c = R_base^T (R_tip e3): the tip's z column expressed in the base frame
        tangent = (np.swapaxes(frames[0], 1, 2) @ frames[1][:, :, 2:3])[:, :, 0]
        lateral = np.hypot(tangent[:, 0], tangent[:, 1])
        beta = np.arctan2(lateral, tangent[:, 2])
        # beta / sin(beta) -> 1 as beta -> 0
        scale = np.where(lateral < 1e-12, 1.0, beta / np.maximum(lateral, 1e-300))
        out = np.empty((self.n_modules, 3))
        out[:, 0] = self.rest_length + qpos[self.slide_qpos].sum(axis=-1)
        out[:, 1:] = tangent[:, :2] * scale[:, None]
        return out

    def bending_rates(self, data: mujoco.MjData) -> np.ndarray:
        """d/dt [L, bx, by] per module to first order in the joint angles, (K, 3).

        A bend_y rotation tilts the link towards +x (bx), a bend_x rotation towards -y.
        """
        return data.qvel[self._rate_dofs].sum(axis=-1) * self._rate_sign

    def readout(self, data: mujoco.MjData) -> Readout:
        """The control loop's read-outs of ``data`` as a batch of one, its arrays fetched once
        (``Readout.of_data``)."""
        return Readout.of_data(self, data)

    def ctrl_from_pressures(self, pressures: np.ndarray) -> np.ndarray:
        """(K, 3) chamber pressures -> (nu,) ctrl vector, every other input at 0."""
        ctrl = np.zeros(self.nu)
        ctrl[self.chamber_ctrl] = np.asarray(pressures).ravel()
        return ctrl

    def chamber_pressures(self, data: mujoco.MjData) -> np.ndarray:
        """The chambers' pressures (K, 3) Pa: the actuators' activations (the lagged state)."""
        return data.act[self.chamber_act]

    def pressures_from_ctrl(self, ctrl: np.ndarray) -> np.ndarray:
        """(..., nu) ctrl -> (..., K, 3) chamber pressures."""
        ctrl = np.asarray(ctrl)
        return ctrl[..., self.actuators]

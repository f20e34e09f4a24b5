"""Statics of the arm held in a constant-curvature shape: gravity pressures and stability.

For module targets cc (K, 3) = [L, alpha, beta] per module, the chain is put in the CC shape
(every link of a module bent equally, ``joint_targets``) at rest, where the joints need the
generalised force qfrc_bias (gravity only, qvel = 0).

- ``gravity_pressures``: the chamber pressures p (K, 3) whose joint torques B^T p (B = the
  actuator moment, chamber area included) best supply qfrc_bias, in the compliance-weighted
  least-squares sense min |C^(1/2) (B^T p - qfrc_bias)|, C = diag(1 / joint stiffness): a
  torque error on a soft joint costs more than one on a stiff joint.
- ``static_stability``: the smallest eigenvalue of the scaled static stiffness at that
  shape; negative means the pose cannot be held open loop.
"""

from __future__ import annotations

import mujoco
import numpy as np
import scipy.linalg

from .chainfk import ChainKinematics
from .robot import ArmLayout

__all__ = ["Statics", "joint_targets"]

STIFFNESS_STEP = 1e-6  # rad or m: central-difference step of the static stiffness
GRAVITY_BLOCK = 256  # poses per vectorised block of ``gravity_along`` (bounds its memory)
# from this many poses on, the chain's frames and gravity load come from one numpy pass
# (``chainfk``) instead of MuJoCo's stages pose by pose: the whole fit measured 3.1 ms either way
# at 96 poses, 4.0 against 4.3 ms at 128, 7.8 against 9.9 ms at 256 (so a rollout's ~400
# control instants gain, the projection's 35-50 rows do not); both give the same numbers to
# round-off (~1e-14)
VECTORISED_POSES = 128


def joint_targets(layout: ArmLayout, cc: np.ndarray, nq: int) -> np.ndarray:
    """qpos (..., nq) that bends every joint of a module equally: the chain's CC shape, for
    targets cc (..., K, 3) (one shape (K, 3) or a stack of them)."""
    cc = np.asarray(cc, dtype=float)
    qpos = np.zeros((*cc.shape[:-2], nq))
    n_seg = layout.segments_per_module
    length, alpha, beta = cc[..., 0], cc[..., 1], cc[..., 2]  # (..., K)
    phi = beta / n_seg
    # each hinge pair must turn e3 into the tangent t = (s cos alpha, s sin alpha, c),
    # s = sin phi, c = cos phi. Rx(a) Ry(b) e3 = (sin b, -sin a cos b, cos a cos b);
    # Ry(b) Rx(a) e3 = (cos a sin b, -sin a, cos a cos b).
    sx, sy, c = np.sin(phi) * np.cos(alpha), np.sin(phi) * np.sin(alpha), np.cos(phi)
    first = layout.x_before_y  # (K, n_seg) per joint pair: is bend_x the outer hinge?
    angle_x = np.where(
        first, np.arctan2(-sy, c)[..., None], np.arcsin(np.clip(-sy, -1, 1))[..., None]
    )
    angle_y = np.where(
        first, np.arcsin(np.clip(sx, -1, 1))[..., None], np.arctan2(sx, c)[..., None]
    )
    qpos[..., layout.slide_qpos] = ((length - layout.rest_length) / n_seg)[..., None]
    qpos[..., layout.bend_x_qpos] = angle_x
    qpos[..., layout.bend_y_qpos] = angle_y
    return qpos


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the first axis (3, ...), broadcast."""
    return np.stack(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


class Statics:
    """Static readouts of ``model`` at CC shapes; owns a scratch MjData of its own."""

    def __init__(self, model: mujoco.MjModel, layout: ArmLayout | None = None):
        self.model = model
        self.layout = layout if layout is not None else ArmLayout(model)
        self._data = mujoco.MjData(model)
        compliance = np.zeros(model.nv)
        compliance[model.jnt_dofadr] = 1.0 / np.maximum(model.jnt_stiffness, 1e-12)
        self._weight = np.sqrt(compliance)  # C^(1/2) of the weighted fit
        self._moment = np.zeros((model.nu, model.nv))
        self._act = self.layout.actuators.ravel()  # (K * 3,) actuator of module i, chamber c
        self._gear = model.actuator_gear[self._act, 0]  # the chamber areas, m^2
        self._hinge = model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE
        self._tendons = self._chamber_tendons()
        # the distinct sites the tendons run through, and each tendon site's place among them
        self._sites, self._site_index = np.unique(self._tendons[0], return_inverse=True)
        self._site_index = self._site_index.reshape(self._tendons[0].shape)
        self._chain = ChainKinematics(model, self._sites)

    def _chamber_tendons(self) -> tuple[np.ndarray, np.ndarray]:
        """The chambers' spatial tendons: sites (C, S) each runs through in order (a shorter one
        padded with its last site: segments of length 0) and first (C, njnt): the first of the
        sites that joint j moves (those between it and the tip; S: none)."""
        model = self.model
        if not np.all(model.actuator_trntype[self._act] == mujoco.mjtTrn.mjTRN_TENDON):
            raise ValueError("every chamber actuator must pull a tendon")
        joints = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
        if not np.all(np.isin(model.jnt_type, joints)):
            raise ValueError("statics handles hinge and slide joints only")
        paths = []
        for tendon in model.actuator_trnid[self._act, 0]:
            first = model.tendon_adr[tendon]
            wraps = slice(first, first + model.tendon_num[tendon])
            if not np.all(model.wrap_type[wraps] == mujoco.mjtWrap.mjWRAP_SITE):
                raise ValueError("a chamber's tendon must run through sites only")
            paths.append(model.wrap_objid[wraps])
        n_sites = max(path.size for path in paths)
        sites = np.array([np.pad(path, (0, n_sites - path.size), mode="edge") for path in paths])
        moves = np.zeros((*sites.shape, model.njnt))
        for index, site in np.ndenumerate(sites):
            body = model.site_bodyid[site]
            while body > 0:
                first = model.body_jntadr[body]
                moves[(*index, slice(first, first + model.body_jntnum[body]))] = 1.0
                body = model.body_parentid[body]
        # a serial chain, routed from the base out: the sites that a joint moves are the
        # tendon's last ones, from site first[c, j] (S: none) on
        count = moves.sum(axis=1).astype(int)  # (C, njnt)
        first = sites.shape[1] - count
        suffix = np.arange(sites.shape[1])[None, :, None] >= first[:, None, :]
        if not np.array_equal(moves.astype(bool), suffix):
            raise ValueError("a chamber's tendon must run from the base outwards along the chain")
        return sites, first

    def _gravity_systems(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The weighted fit's matrices (M, nv, C) and right-hand sides (M, nv) at rest at
        every row of ``qpos`` (M, nq); C = K * 3 chambers.

        The right-hand side is qfrc_bias at rest, and the frames come with it: for fewer than
        ``VECTORISED_POSES`` rows from MuJoCo's own stages pose by pose (``_mujoco_frames``: the
        very numbers ``mj_forward`` gives, without its collision detection, constraints and
        solver), for more from one numpy pass over the chain (``chainfk``: the same numbers to
        round-off, a fraction of the cost for a rollout's ~400 control instants).  The
        chambers' moments are the derivatives of their spatial tendons' lengths, L = sum
        |x_(s+1) - x_s| over the tendon's sites, by the chain rule, for all rows at once: with
        f_s = u_(s-1) - u_s (the unit directions of the segments into and out of site s),
        dL/dq_j = a_j . sum_s (x_s - p_j) x f_s over the sites that hinge j (axis a_j, anchor
        p_j) moves, a_j . sum_s f_s for a slide; times the gear (the chamber area).  Equal to
        ``mj_forward``'s actuator_moment to round-off (tested); ``mj_tendon`` would build a
        dense Jacobian per site, most of the cost.
        """
        model = self.model
        n = qpos.shape[0]
        if n >= VECTORISED_POSES:
            chain = self._chain.frames(qpos)
            xpos, anchor, axis, bias = (chain[k] for k in ("site_xpos", "anchor", "axis", "bias"))
        else:
            xpos, anchor, axis, bias = self._mujoco_frames(qpos)
        sites, first = self._tendons
        # component first, (3, M, C, S): every operation below runs over contiguous rows
        x = np.moveaxis(xpos, -1, 0)[:, :, self._site_index]
        seg = x[..., 1:] - x[..., :-1]  # exactly 0 between padding sites
        norm = np.sqrt(seg[0] ** 2 + seg[1] ** 2 + seg[2] ** 2)
        unit = seg / np.where(norm > 0, norm, 1.0)
        force = np.zeros_like(x)
        force[..., 1:] += unit
        force[..., :-1] -= unit
        # a . ((x - p) x f) = [a, -(a x p)] . [x x f, f] for a hinge, [0, a] . [x x f, f] for a
        # slide: one 6-vector per joint (6, M, njnt) and one per site (6, M, C, S)
        anchor, axis = np.moveaxis(anchor, -1, 0), np.moveaxis(axis, -1, 0)
        joint = np.concatenate([axis * self._hinge, -_cross(axis, anchor) * self._hinge])
        joint[3:] += axis * ~self._hinge
        site = np.concatenate([_cross(x, force), force])
        # summed over the sites that joint j moves: from site first[c, j] to the tip
        tail = np.zeros((*site.shape[:-1], site.shape[-1] + 1))
        np.cumsum(site, axis=-1, out=tail[..., 1:])
        tail = tail[..., -1:] - tail  # tail[..., s]: the sum from site s to the last
        summed = tail[:, :, np.arange(sites.shape[0])[:, None], first]  # (6, M, C, njnt)
        per_joint = np.einsum("kmcj,kmj->mjc", summed, joint)
        moment = np.zeros((n, model.nv, sites.shape[0]))
        moment[:, model.jnt_dofadr] = per_joint * self._gear
        return moment * self._weight[:, None], bias * self._weight

    def _mujoco_frames(self, qpos: np.ndarray) -> tuple:
        """The tendon sites' positions (M, S, 3), joint anchors and axes (M, njnt, 3) and
        qfrc_bias (M, nv) at rest at every row of ``qpos``, from MuJoCo's stages pose by pose
        (kinematics, centre-of-mass frames, recursive Newton-Euler at qvel = 0)."""
        model, data = self.model, self._data
        n = qpos.shape[0]
        bias = np.empty((n, model.nv))
        xpos = np.empty((n, self._sites.size, 3))
        anchor, axis = np.empty((n, model.njnt, 3)), np.empty((n, model.njnt, 3))
        data.qvel[:] = 0.0
        for row in range(n):
            data.qpos[:] = qpos[row]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            mujoco.mj_comVel(model, data)  # zero at rest; the recursion reads it
            mujoco.mj_rne(model, data, 0, bias[row])
            xpos[row] = data.site_xpos[self._sites]
            anchor[row], axis[row] = data.xanchor, data.xaxis
        return xpos, anchor, axis, bias

    def gravity_along(self, cc_ref: np.ndarray) -> np.ndarray:
        """Chamber pressures (M, K, 3) Pa that hold the static gravity load at every row of
        ``cc_ref`` (M, K, 3), exactly (the weighted fit of the module docstring, solved by its
        normal equations: the weighted moments are near orthogonal, condition number ~1.2).

        A row equal to an earlier one (a hold) reuses its answer, so a trajectory of holds
        costs one evaluation per distinct target; the rest is computed in blocks of rows.
        """
        cc_ref = np.asarray(cc_ref, dtype=float)
        flat = cc_ref.reshape(cc_ref.shape[0], -1)
        if flat.shape[0] == 1:
            distinct, inverse = flat, np.zeros(1, dtype=int)
        else:
            distinct, inverse = np.unique(flat, axis=0, return_inverse=True)
        qpos = joint_targets(self.layout, distinct.reshape(-1, *cc_ref.shape[1:]), self.model.nq)
        out = np.empty((distinct.shape[0], self._act.size))
        for first in range(0, distinct.shape[0], GRAVITY_BLOCK):
            rows = slice(first, first + GRAVITY_BLOCK)
            a_mat, b_vec = self._gravity_systems(qpos[rows])
            a_t = np.swapaxes(a_mat, -1, -2)
            out[rows] = np.linalg.solve(a_t @ a_mat, (a_t @ b_vec[:, :, None]))[:, :, 0]
        return out[inverse.reshape(-1)].reshape(cc_ref.shape)

    def gravity_pressures(self, cc: np.ndarray) -> np.ndarray:
        """Chamber pressures (K, 3) Pa that hold the static gravity load at shape ``cc`` (K, 3)."""
        return self.gravity_along(np.asarray(cc, dtype=float)[None])[0]

    def _apply(self, pressures: np.ndarray) -> None:
        """Hold ``pressures`` (K, 3) Pa: as valve command and as chamber state (the lag's)."""
        data = self._data
        data.ctrl[:] = self.layout.ctrl_from_pressures(pressures)
        data.act[self.layout.chamber_act.ravel()] = np.asarray(pressures).ravel()

    def _net_force(self, q: np.ndarray) -> np.ndarray:
        """qfrc_passive + qfrc_actuator - qfrc_bias at rest at ``q``: the stages of
        ``mj_forward`` these need (positions, tendons, transmission, velocities, actuation),
        without its collision detection, constraints and solver (the same numbers, tested)."""
        model, data = self.model, self._data
        data.qpos[:] = q
        data.qvel[:] = 0.0
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_tendon(model, data)
        mujoco.mj_transmission(model, data)
        mujoco.mj_fwdVelocity(model, data)
        mujoco.mj_fwdActuation(model, data)
        return data.qfrc_passive + data.qfrc_actuator - data.qfrc_bias

    def _stiffness(self, q0: np.ndarray) -> np.ndarray:
        """H = -d(net force)/dq at q0 by central differences (hinge and slide joints only:
        qpos and qvel indices coincide)."""
        model = self.model
        stiffness = np.empty((model.nv, model.nv))
        for j in range(model.nv):
            dq = np.zeros(model.nq)
            dq[j] = STIFFNESS_STEP
            stiffness[:, j] = -(self._net_force(q0 + dq) - self._net_force(q0 - dq)) / (
                2 * STIFFNESS_STEP
            )
        return stiffness

    def static_stability(self, cc: np.ndarray, pressures: np.ndarray) -> float:
        """Smallest eigenvalue of the arm's static stiffness at target ``cc`` (K, 3).

        The arm is put in the target shape under chamber ``pressures`` (K, 3) Pa; the
        stiffness H = -d(qfrc_passive + qfrc_actuator - qfrc_bias)/dq (central differences),
        symmetrised and scaled by the joint stiffnesses, is 1 for a bare spring chain.  A
        negative value means the pose cannot be held open loop: gravity (e.g. a module held
        out past the horizontal) pulls it away faster than the silicone pushes it back.
        """
        model = self.model
        self._apply(pressures)
        stiffness = self._stiffness(joint_targets(self.layout, cc, model.nq))
        self._apply(np.zeros_like(pressures))
        scale = np.sqrt(model.jnt_stiffness[model.dof_jntid])
        sym = 0.5 * (stiffness + stiffness.T) / np.outer(scale, scale)
        return float(np.linalg.eigvalsh(sym)[0])

    def equilibrium(
        self,
        cc: np.ndarray,
        pressures: np.ndarray,
        *,
        start: np.ndarray | None = None,
        tol: float = 1e-9,
        iterations: int = 20,
    ) -> np.ndarray:
        """qpos (nq,) of the arm at rest under chamber ``pressures`` (K, 3) Pa, near shape
        ``cc`` (K, 3) (or from qpos ``start``): chord Newton on the net joint force, with the
        stiffness of ``_stiffness`` at the first iterate.  Raises ``RuntimeError`` if it does
        not converge (an unstable pose: see ``static_stability``)."""
        model = self.model
        self._apply(pressures)
        q = joint_targets(self.layout, cc, model.nq) if start is None else start.copy()
        scale = np.maximum(model.jnt_stiffness[model.dof_jntid], 1e-12)
        factor = None  # chord Newton: one stiffness (the costly part), reused while it converges
        converged = False
        for _ in range(iterations + 1):
            force = self._net_force(q)
            converged = bool(np.max(np.abs(force) / scale) < tol)  # rad (or m) of deflection
            if converged:
                break
            if factor is None:
                factor = scipy.linalg.lu_factor(self._stiffness(q))
            q = q + scipy.linalg.lu_solve(factor, force)
        self._apply(np.zeros_like(pressures))
        if not converged:
            raise RuntimeError(f"no static equilibrium found near cc = {np.round(cc, 4).tolist()}")
        return q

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

from stiffflop_sim.physics.chainfk import ChainKinematics
from stiffflop_sim.physics.layout import ArmLayout, small_strain_stiffness
from stiffflop_sim.physics.tendon_moments import SpatialMoments, fixed_moments

__all__ = ["Statics", "joint_targets"]

STIFFNESS_STEP = 1e-6  # rad or m: central-difference step of the static stiffness
GRAVITY_BLOCK = 256  # poses per block of ``gravity_along``: a last one of fewer goes by its size
# poses of vectorised blocks computed in one pass: bounds the memory (~6 kB a pose); the same
# numbers as block by block, at less cost (docs/constants.md#statics)
GRAVITY_PASS = 1024
# poses from which the frames and gravity load come from one numpy pass (``chainfk``), not
# MuJoCo's stages pose by pose: about where it gets cheaper; the same numbers to ~1e-14
# (docs/constants.md#statics)
VECTORISED_POSES = 128
# chord steps with the joints' diagonal stiffness before ``equilibrium`` builds the full one:
# well above the steps the experiment's targets need (docs/constants.md#statics)
DIAGONAL_CHORD_STEPS = 30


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


def _actuation_is_constant(model: mujoco.MjModel, chambers: np.ndarray) -> bool:
    """Whether qfrc_actuator is the same at every q while ``Statics`` holds pressures (given
    that the ``chambers`` (C,) pull fixed tendons, constant moments): no actuator has a bias
    (which reads its length), the chambers' gains are fixed (gain x pressure, whatever the
    length), and every other actuator is a plain input (no activation), which ``_apply``
    holds at 0, so that its force is 0 whatever its gain and moment."""
    others = np.setdiff1d(np.arange(model.nu), chambers)
    return bool(
        np.all(model.actuator_biastype == mujoco.mjtBias.mjBIAS_NONE)
        and np.all(model.actuator_gaintype[chambers] == mujoco.mjtGain.mjGAIN_FIXED)
        and np.all(model.actuator_dyntype[others] == mujoco.mjtDyn.mjDYN_NONE)
    )


def _distinct_sorted(flat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(flat, axis=0, return_inverse=True)``: the distinct rows of ``flat`` (R, C)
    in lexicographic order and each row's index among them, by one ``np.lexsort`` and a
    comparison of neighbours (~2x cheaper for a rollout's rows; the same arrays, tested)."""
    order = np.lexsort(flat.T[::-1])
    ordered = flat[order]
    new = np.empty(order.size, dtype=bool)
    new[0] = True
    np.any(ordered[1:] != ordered[:-1], axis=1, out=new[1:])
    inverse = np.empty(order.size, dtype=np.intp)
    inverse[order] = np.cumsum(new) - 1
    return ordered[new], inverse


def _passes(n: int) -> list[slice]:
    """The row slices of ``gravity_along``: its blocks of ``GRAVITY_BLOCK`` rows (the last one
    shorter), the vectorised ones merged into passes of ``GRAVITY_PASS`` rows (the last pass
    with the last block, if that is vectorised too); a last block of fewer than
    ``VECTORISED_POSES`` rows stays on its own (MuJoCo's route)."""
    full = n - n % GRAVITY_BLOCK
    cuts = [*range(0, full, GRAVITY_PASS), full]
    if full and n - full >= VECTORISED_POSES:
        cuts[-1] = n
    elif n > full:
        cuts.append(n)
    return [slice(a, b) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]


class Statics:
    """Static readouts of ``model`` at CC shapes; owns a scratch MjData of its own."""

    def __init__(self, model: mujoco.MjModel, layout: ArmLayout | None = None):
        self.model = model
        self.layout = layout if layout is not None else ArmLayout(model)
        self._data = mujoco.MjData(model)
        # the joints' small-strain stiffness: their own, or the fibres' (model/fibres.py)
        self._stiffness_diag = small_strain_stiffness(model)
        self._chord_diagonal = np.maximum(self._stiffness_diag, 1e-12)  # ``equilibrium``'s
        compliance = 1.0 / self._chord_diagonal
        self._weight = np.sqrt(compliance)  # C^(1/2) of the weighted fit
        self._act = self.layout.actuators.ravel()  # (K * 3,) actuator of module i, chamber c
        self._fixed = fixed_moments(model, self._act)  # (nv, C), or None: spatial tendons
        if self._fixed is None:
            self._spatial = SpatialMoments(model, self._act)
            sites = self._spatial.sites
        else:
            # constant moments: the fit is one linear map of the weighted gravity load,
            # p = A^+ C^(1/2) qfrc_bias, A = C^(1/2) B^T (full column rank)
            self._fit = np.linalg.pinv(self._fixed * self._weight[:, None])  # (C, nv)
            sites = np.zeros(0, dtype=int)
        self._chain = ChainKinematics(model, sites)
        self.last_chord = None  # ``equilibrium``'s full-stiffness factor, if it built one
        # ``_net_force``'s shortcut: qfrc_actuator under the pressures held, kept by ``_apply``
        # where it does not depend on q (None: not kept, every stage is taken)
        self._constant_actuation = self._fixed is not None and _actuation_is_constant(
            model, self._act
        )
        self._tendon_springs = bool(np.any(model.tendon_stiffness > 0))
        self._actuation = None
        if self._constant_actuation:  # the moments, once: ``_apply`` reuses them
            self._net_force(model.qpos0)

    def _gravity_systems(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The weighted fit's matrices (M, nv, C) and right-hand sides (M, nv) at rest at
        every row of ``qpos`` (M, nq); C = K * 3 chambers.

        The right-hand side is qfrc_bias at rest, and the frames come with it: for fewer than
        ``VECTORISED_POSES`` rows from MuJoCo's own stages pose by pose (``_mujoco_frames``: the
        very numbers ``mj_forward`` gives, without its collision detection, constraints and
        solver), for more from one numpy pass over the chain (``chainfk``: the same numbers to
        round-off, a fraction of the cost for a rollout's ~400 control instants).  The matrix
        is the chambers' moments (``tendon_moments``): constant for fixed tendons, by the chain
        rule from the frames for spatial ones.
        """
        xpos, anchor, axis, bias = self._frames(qpos)
        if self._fixed is not None:
            moment = np.broadcast_to(self._fixed, (qpos.shape[0], *self._fixed.shape))
        else:
            moment = self._spatial(xpos, anchor, axis)
        return moment * self._weight[:, None], bias * self._weight

    def _frames(self, qpos: np.ndarray) -> tuple:
        if qpos.shape[0] >= VECTORISED_POSES:
            chain = self._chain.frames(qpos)
            return tuple(chain[k] for k in ("site_xpos", "anchor", "axis", "bias"))
        return self._mujoco_frames(qpos)

    def _mujoco_frames(self, qpos: np.ndarray, frames: bool = True) -> tuple:
        """The tendon sites' positions (M, S, 3), joint anchors and axes (M, njnt, 3) (left
        unset unless ``frames``) and qfrc_bias (M, nv) at rest at every row of ``qpos``, from
        MuJoCo's stages pose by pose (kinematics, centre-of-mass frames, recursive Newton-Euler
        at qvel = 0, where the velocity stage gives zeros)."""
        model, data = self.model, self._data
        n = qpos.shape[0]
        bias = np.empty((n, model.nv))
        sites = self._chain.sites
        xpos = np.empty((n, sites.size, 3))
        anchor, axis = np.empty((n, model.njnt, 3)), np.empty((n, model.njnt, 3))
        data.qvel[:] = 0.0
        # the recursion reads the body velocities and cdof's derivative, which vanish at rest
        # in every pose: zeroed once, not by mj_comVel at every pose (the same numbers)
        data.cvel[:] = 0.0
        data.cdof_dot[:] = 0.0
        for row in range(n):
            data.qpos[:] = qpos[row]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            mujoco.mj_rne(model, data, 0, bias[row])
            if frames:
                xpos[row] = data.site_xpos[sites]
                anchor[row], axis[row] = data.xanchor, data.xaxis
        return xpos, anchor, axis, bias

    def _load(self, qpos: np.ndarray) -> np.ndarray:
        """qfrc_bias (M, nv) at rest at every row of ``qpos``: ``_frames``'s last part alone
        (fixed tendons need no frames), by the same route and so the same numbers."""
        if qpos.shape[0] >= VECTORISED_POSES:
            return self._chain.frames(qpos)["bias"]
        return self._mujoco_frames(qpos, frames=False)[3]

    def gravity_along(self, cc_ref: np.ndarray) -> np.ndarray:
        """Chamber pressures (M, K, 3) Pa that hold the static gravity load at every row of
        ``cc_ref`` (M, K, 3), exactly (the weighted fit of the module docstring: for fixed
        tendons one constant linear map of the load, for spatial ones solved pose by pose by
        its normal equations, the weighted moments being near orthogonal, condition ~1.2).

        A row equal to an earlier one (a hold) reuses its answer, so a trajectory of holds
        costs one evaluation per distinct target; the rest is computed in blocks of rows.
        """
        cc_ref = np.asarray(cc_ref, dtype=float)
        flat = cc_ref.reshape(cc_ref.shape[0], -1)
        if flat.shape[0] == 1:
            distinct, inverse = flat, np.zeros(1, dtype=int)
        else:
            distinct, inverse = _distinct_sorted(flat)
        qpos = joint_targets(self.layout, distinct.reshape(-1, *cc_ref.shape[1:]), self.model.nq)
        out = np.empty((distinct.shape[0], self._act.size))
        for rows in _passes(distinct.shape[0]):
            if self._fixed is not None:
                load = self._load(qpos[rows]) * self._weight  # (M, nv)
                # plain products and sums (no BLAS): a pose's numbers do not depend on its batch
                out[rows] = (load[:, None, :] * self._fit).sum(axis=-1)
                continue
            a_mat, b_vec = self._gravity_systems(qpos[rows])
            a_t = np.swapaxes(a_mat, -1, -2)
            out[rows] = np.linalg.solve(a_t @ a_mat, (a_t @ b_vec[:, :, None]))[:, :, 0]
        return out[inverse.reshape(-1)].reshape(cc_ref.shape)

    def load_pressures(self, qpos: np.ndarray, load: np.ndarray) -> np.ndarray:
        """Chamber pressures (M, C) Pa whose joint forces best supply the generalised forces
        ``load`` (M, nv) at the rows of ``qpos`` (M, nq): the weighted fit of the module
        docstring, for any load (``motion`` gives it the arm's inertial forces)."""
        weighted = np.asarray(load, dtype=float) * self._weight
        if self._fixed is not None:
            return (weighted[:, None, :] * self._fit).sum(axis=-1)
        xpos, anchor, axis, _ = self._frames(qpos)
        a_mat = self._spatial(xpos, anchor, axis) * self._weight[:, None]
        a_t = np.swapaxes(a_mat, -1, -2)
        return np.linalg.solve(a_t @ a_mat, (a_t @ weighted[:, :, None]))[:, :, 0]

    def gravity_pressures(self, cc: np.ndarray) -> np.ndarray:
        """Chamber pressures (K, 3) Pa that hold the static gravity load at shape ``cc`` (K, 3)."""
        return self.gravity_along(np.asarray(cc, dtype=float)[None])[0]

    def _apply(self, pressures: np.ndarray) -> None:
        """Hold ``pressures`` (K, 3) Pa: as valve command and as chamber state (the lag's)."""
        data = self._data
        data.ctrl[:] = self.layout.ctrl_from_pressures(pressures)
        data.act[self.layout.chamber_act.ravel()] = np.asarray(pressures).ravel()
        self._actuation = None  # the next ``_net_force`` takes every stage, unless:
        if self._constant_actuation:
            # the moments are the constant ones the first full pass left in the data, and
            # the forces read ctrl and act alone: the actuation stage alone gives the same
            # qfrc_actuator as every stage (tested)
            mujoco.mj_fwdActuation(self.model, data)
            self._actuation = data.qfrc_actuator.copy()

    def _net_force(self, q: np.ndarray) -> np.ndarray:
        """qfrc_passive + qfrc_actuator - qfrc_bias at rest at ``q``: the stages of
        ``mj_forward`` these need (positions, tendons, transmission, velocities, actuation),
        without its collision detection, constraints and solver (the same numbers, tested).

        Where the actuation does not depend on q (``_actuation_is_constant``), ``_apply``
        keeps qfrc_actuator of the pressures it holds, and the calls take only the stages of
        the other two terms at rest: positions and centre-of-mass frames, tendon lengths where
        tendons have springs, the passive forces and the bias by recursive Newton-Euler (the
        body velocities and cdof's derivative stay zero at qvel = 0, as the constructor's full
        pass left them).  The same numbers to the bit (tested), at about a third of the cost
        of the equilibria's ~400 evaluations a reference."""
        model, data = self.model, self._data
        data.qpos[:] = q
        if self._actuation is not None:
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            if self._tendon_springs:
                mujoco.mj_tendon(model, data)
            mujoco.mj_passive(model, data)
            mujoco.mj_rne(model, data, 0, data.qfrc_bias)
            return data.qfrc_passive + self._actuation - data.qfrc_bias
        data.qvel[:] = 0.0
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_tendon(model, data)
        mujoco.mj_transmission(model, data)
        mujoco.mj_fwdVelocity(model, data)
        mujoco.mj_fwdActuation(model, data)
        return data.qfrc_passive + data.qfrc_actuator - data.qfrc_bias

    def stiffness_at(self, q0: np.ndarray) -> np.ndarray:
        """The arm's static stiffness H (nv, nv) at qpos ``q0`` under the pressures last held
        (none, outside ``equilibrium`` and ``static_stability``): ``_stiffness``."""
        return self._stiffness(q0)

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
        scale = np.sqrt(self._stiffness_diag)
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
        chord: tuple | None = None,
    ) -> np.ndarray:
        """qpos (nq,) of the arm at rest under chamber ``pressures`` (K, 3) Pa, near shape
        ``cc`` (K, 3) (or from qpos ``start``), to ``tol`` rad (or m) of joint deflection.

        Chord Newton on the net joint force: first with the joints' own stiffness as the chord
        (free: the chamber moments are constant for fixed tendons and gravity's stiffness is
        small against the silicone's, so it converges in ~10 steps), and if that has not
        converged within ``DIAGONAL_CHORD_STEPS``, on with the full stiffness of
        ``_stiffness`` at that iterate (the costly part: 2 nv force evaluations) for up to
        ``iterations`` more.  ``chord``, the ``last_chord`` of an earlier solve at a nearby
        pose, skips the diagonal steps: that full chord from the first step.  ``last_chord``
        keeps the factor the solve used (None: the diagonal chord sufficed).  Raises
        ``RuntimeError`` if it does not converge (an unstable pose: see ``static_stability``)."""
        model = self.model
        self._apply(pressures)
        q = joint_targets(self.layout, cc, model.nq) if start is None else start.copy()
        scale = self._chord_diagonal
        factor = chord  # the full stiffness, once the diagonal chord has not converged
        diagonal_steps = DIAGONAL_CHORD_STEPS if chord is None else 0
        converged = False
        for step in range(DIAGONAL_CHORD_STEPS + iterations + 1):
            force = self._net_force(q)
            scaled = force / scale  # |force| / scale, and the diagonal chord's step
            converged = bool(np.abs(scaled).max() < tol)
            if converged:
                break
            if step < diagonal_steps:
                q = q + scaled
                continue
            if factor is None:
                factor = scipy.linalg.lu_factor(self._stiffness(q))
            q = q + scipy.linalg.lu_solve(factor, force)
        self._apply(np.zeros_like(pressures))
        self.last_chord = factor
        if not converged:
            raise RuntimeError(f"no static equilibrium found near cc = {np.round(cc, 4).tolist()}")
        return q

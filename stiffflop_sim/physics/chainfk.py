"""Forward kinematics and gravity load of the arm's joint chain in numpy, many poses at once.

``statics`` needs, at every control instant's constant-curvature shape, the world frames of
the joints (anchors and axes), the positions of the chambers' tendon sites and the generalised
gravity force qfrc_bias at rest.  MuJoCo gives them one pose per call (``mj_kinematics``,
``mj_comPos``, ``mj_rne``), so ~400 poses a rollout cost ~400 x 4 calls from Python.  Here the
same quantities come from one pass over the bodies, each step vectorised over the poses:

- body i: x_i = x_p + R_p body_pos_i, R_i = R_p R(body_quat_i), then per joint j of the body
  (MuJoCo's order): axis a_j = R_i jnt_axis_j, anchor p_j = x_i + R_i jnt_pos_j; a slide moves
  x_i by a_j (q_j - qpos0_j); a hinge turns R_i by the axis-angle (jnt_axis_j, q_j - qpos0_j)
  and puts x_i = p_j - R_i jnt_pos_j (``mj_kinematics``);
- the centre of mass of body i is x_i + R_i body_ipos_i, and at rest (qvel = 0) qfrc_bias is
  gravity alone: for a hinge, a_j . ((S_j - M_j p_j) x (-g)), for a slide -a_j . (M_j g),
  with M_j and S_j the mass and first mass moment of the subtree that joint j moves.

The numbers are MuJoCo's to round-off (rotation matrices here, quaternions there; tested to
1e-12 relative).  Hinge and slide joints only; a mocap body (moved by no joint) is skipped.
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["ChainKinematics"]


def _quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion [w, x, y, z]."""
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, dtype=float))
    return out.reshape(3, 3)


class ChainKinematics:
    """Frames and gravity load of ``model``'s bodies at many joint positions at once."""

    def __init__(self, model: mujoco.MjModel, sites: np.ndarray):
        joints = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
        if not np.all(np.isin(model.jnt_type, joints)):
            raise ValueError("ChainKinematics handles hinge and slide joints only")
        self.model = model
        self.sites = np.asarray(sites, dtype=int).ravel()  # the sites whose positions it gives
        self._bodies = [b for b in range(1, model.nbody) if model.body_mocapid[b] < 0]
        self._rot = {b: _quat_to_matrix(model.body_quat[b]) for b in self._bodies}
        self._identity = {b: np.array_equal(model.body_quat[b], [1, 0, 0, 0]) for b in self._bodies}
        # per joint: the coordinate axis its unit axis is (0, 1, 2; -1: another direction), so
        # that a hinge turns two columns of the frame (the general case by Rodrigues' formula)
        self._coordinate = np.array([_coordinate_axis(a) for a in model.jnt_axis])
        # the non-zero components of each constant offset and axis: R v as a sum of few columns
        self._body_pos = [_terms(v) for v in model.body_pos]
        self._jnt_pos = [_terms(v) for v in model.jnt_pos]
        self._jnt_axis = [_terms(v) for v in model.jnt_axis]
        self._ipos = [_terms(v) for v in model.body_ipos]
        # per body: which of ``sites`` sit on it (rows) and their offsets in its frame
        site_body = model.site_bodyid[self.sites]
        self._site_rows = {}
        for body in range(model.nbody):
            rows = np.flatnonzero(site_body == body)
            self._site_rows[body] = (rows, model.site_pos[self.sites[rows]])
        self._hinge = model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE
        self._hinge_rows = np.flatnonzero(self._hinge)
        self._slide_rows = np.flatnonzero(~self._hinge)
        # qfrc_bias at rest is gravity alone (fluid forces vanish at rest and, like gravity
        # compensation, are passive forces in MuJoCo, not part of the bias)
        off = model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_GRAVITY
        self._gravity = np.zeros(3) if off else np.array(model.opt.gravity, dtype=float)

    def frames(self, qpos: np.ndarray) -> dict:
        """For joint positions qpos (M, nq): site positions ``site_xpos`` (M, S, 3) of
        ``sites``, joint ``anchor`` and ``axis`` (M, njnt, 3), and ``bias`` (M, nv), the
        generalised gravity force at rest (qfrc_bias at qvel = 0).

        The poses run along the last axis: a frame is its three columns (3, M) each, a vector
        (3, M), so that a hinge about a coordinate axis makes two new columns and nothing else
        is copied."""
        model = self.model
        qpos = np.asarray(qpos, dtype=float)
        n = qpos.shape[0]
        angle = (qpos[:, model.jnt_qposadr] - model.qpos0[model.jnt_qposadr]).T  # (njnt, M)
        cos, sin = np.ones_like(angle), np.zeros_like(angle)  # the hinges' (slides use none)
        hinges, slides = self._hinge_rows, self._slide_rows
        cos[hinges], sin[hinges] = np.cos(angle[hinges]), np.sin(angle[hinges])
        world = np.zeros((3, n))
        unit = [np.zeros((3, n)) for _ in range(3)]
        for k in range(3):
            unit[k][k] = 1.0
        pos, rot = {0: world}, {0: unit}
        com = np.zeros((model.nbody, 3, n))
        anchor = np.zeros((model.njnt, 3, n))
        axis = np.zeros((model.njnt, 3, n))
        site_xpos = np.zeros((self.sites.size, 3, n))
        for body in self._bodies:
            parent = model.body_parentid[body]
            r = rot[parent]
            x = _shifted(pos[parent], r, self._body_pos[body])
            if not self._identity[body]:
                local = self._rot[body]
                r = [sum(r[i] * local[i, k] for i in range(3)) for k in range(3)]
            first = model.body_jntadr[body]
            for j in range(first, first + model.body_jntnum[body]):
                axis[j] = _apply(r, self._jnt_axis[j])
                offset = self._jnt_pos[j]
                anchor[j] = _shifted(x, r, offset)
                if self._hinge[j]:
                    r = _turn(r, self._coordinate[j], model.jnt_axis[j], cos[j], sin[j])
                    # x - 0 is x: a joint at the body's origin leaves it where it is
                    x = anchor[j] - _apply(r, offset) if offset else anchor[j]
                else:
                    x = x + axis[j] * angle[j]
            pos[body], rot[body] = x, r
            com[body] = _shifted(x, r, self._ipos[body])
            rows, offsets = self._site_rows[body]
            if rows.size:  # x + R site_pos for the sites on this body, (S_b, 3, M)
                site_xpos[rows] = x + sum(r[k] * offsets[:, k, None, None] for k in range(3))
        # subtree mass and first mass moment, children into parents (parents precede children)
        moment = model.body_mass[:, None, None] * com
        mass = model.body_mass.copy()
        for body in range(model.nbody - 1, 0, -1):
            parent = model.body_parentid[body]
            moment[parent] += moment[body]
            mass[parent] += mass[body]
        # each joint kind's load on its own rows; plain products and sums (not einsum): a
        # pose's numbers do not depend on its batch
        jbody = model.jnt_bodyid
        hinge_body, up = jbody[hinges], -self._gravity
        lever = moment[hinge_body] - mass[hinge_body][:, None, None] * anchor[hinges]
        l0, l1, l2 = lever[:, 0], lever[:, 1], lever[:, 2]
        torque = np.stack(  # lever x (-g), as np.cross computes it
            [l1 * up[2] - l2 * up[1], l2 * up[0] - l0 * up[2], l0 * up[1] - l1 * up[0]], axis=1
        )
        bias = np.zeros((n, model.nv))
        bias[:, model.jnt_dofadr[hinges]] = (axis[hinges] * torque).sum(axis=1).T
        slide_body = jbody[slides]
        pull = (axis[slides] * self._gravity[:, None]).sum(axis=1)
        bias[:, model.jnt_dofadr[slides]] = (-mass[slide_body][:, None] * pull).T
        return {
            "site_xpos": np.transpose(site_xpos, (2, 0, 1)),
            "anchor": np.transpose(anchor, (2, 0, 1)),
            "axis": np.transpose(axis, (2, 0, 1)),
            "bias": bias,
        }


def _coordinate_axis(vec: np.ndarray) -> int:
    """k if ``vec`` is the unit coordinate axis e_k, else -1."""
    nonzero = np.flatnonzero(vec)
    return int(nonzero[0]) if nonzero.size == 1 and vec[nonzero[0]] == 1.0 else -1


def _terms(vec: np.ndarray) -> list[tuple[int, float]]:
    """The non-zero components (k, v_k) of ``vec`` (3,)."""
    return [(int(k), float(vec[k])) for k in np.flatnonzero(vec)]


def _apply(rot: list, terms: list[tuple[int, float]]) -> np.ndarray | float:
    """R v (3, M) for a frame R given by its columns (3 of (3, M)) and one vector v given by
    its non-zero components ``terms`` (``_terms``): most of the chain's offsets and axes lie
    along one coordinate axis, so R v is a column, or a column times a number (0.0 for v = 0).
    The sum starts from its first term, not from 0.0 + it (the same numbers, but for the sign
    of a zero: -0.0 + 0.0 is +0.0), one array operation fewer per term."""
    out = 0.0
    for n, (k, value) in enumerate(terms):
        term = rot[k] if value == 1.0 else rot[k] * value
        out = term if n == 0 else out + term
    return out


def _shifted(x: np.ndarray, rot: list, terms: list[tuple[int, float]]) -> np.ndarray:
    """x + R v (``_apply``), and x itself for v = 0 (x + 0.0 is x but for the sign of a zero)."""
    return x + _apply(rot, terms) if terms else x


def _turn(rot: list, k: int, axis: np.ndarray, cos: np.ndarray, sin: np.ndarray) -> list:
    """The columns of R R(axis, angle), given cos and sin (M,) of the angle.  About the
    coordinate axis e_k (k >= 0) only the columns i, j (e_i x e_j = e_k) change: c R_i + s R_j
    and c R_j - s R_i; about another axis, Rodrigues' formula."""
    if k >= 0:
        i, j = (k + 1) % 3, (k + 2) % 3
        out = list(rot)
        out[i] = cos * rot[i] + sin * rot[j]
        out[j] = cos * rot[j] - sin * rot[i]
        return out
    skew = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    outer = np.outer(axis, axis)
    local = [
        [cos * (a == b) + sin * skew[a, b] + (1.0 - cos) * outer[a, b] for b in range(3)]
        for a in range(3)
    ]  # R(axis, angle)[a][b], (M,) each
    return [sum(rot[a] * local[a][b] for a in range(3)) for b in range(3)]

"""The chambers' moments: how each chamber's tendon length changes with each joint.

A chamber actuator of gear A (the chamber area) on a tendon of length L(q) applies the joint
forces A p dL/dq; ``Statics`` needs dL/dq at many poses at once for the gravity fit.

- A fixed tendon (the default, ``SimParams.chamber_tendon = "fixed"``): L = sum_j c_j q_j, so
  dL/dq is the constant coefficient vector, read from the model once (``fixed_moments``).
- A spatial tendon through sites: dL/dq by the chain rule over its straight segments
  (``SpatialMoments``), from the sites' positions and the joints' anchors and axes at each pose.
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["SpatialMoments", "fixed_moments"]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the first axis (3, ...), broadcast."""
    return np.stack(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _wraps(model: mujoco.MjModel, tendon: int) -> slice:
    first = model.tendon_adr[tendon]
    return slice(first, first + model.tendon_num[tendon])


def fixed_moments(model: mujoco.MjModel, actuators: np.ndarray) -> np.ndarray | None:
    """dL/dq (nv, C) times the gear of the chamber ``actuators`` (C,) if every one pulls a fixed
    tendon (constant at every pose), else None (a spatial tendon: ``SpatialMoments``)."""
    if not np.all(model.actuator_trntype[actuators] == mujoco.mjtTrn.mjTRN_TENDON):
        raise ValueError("every chamber actuator must pull a tendon")
    tendons = model.actuator_trnid[actuators, 0]
    kinds = [model.wrap_type[_wraps(model, t)] for t in tendons]
    if not all(np.all(kind == mujoco.mjtWrap.mjWRAP_JOINT) for kind in kinds):
        return None
    moment = np.zeros((model.nv, actuators.size))
    for c, tendon in enumerate(tendons):
        wraps = _wraps(model, tendon)
        for joint, coefficient in zip(model.wrap_objid[wraps], model.wrap_prm[wraps], strict=True):
            moment[model.jnt_dofadr[joint], c] += coefficient
    return moment * model.actuator_gear[actuators, 0]


class SpatialMoments:
    """dL/dq of spatial chamber tendons that run through sites only, from the base outwards."""

    def __init__(self, model: mujoco.MjModel, actuators: np.ndarray):
        self.model = model
        self._gear = model.actuator_gear[actuators, 0]
        self._hinge = model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE
        self._paths, self._first = self._chamber_paths(model, model.actuator_trnid[actuators, 0])
        # the distinct sites the tendons run through, and each tendon site's place among them
        self.sites, index = np.unique(self._paths, return_inverse=True)
        self._site_index = index.reshape(self._paths.shape)

    @staticmethod
    def _chamber_paths(model: mujoco.MjModel, tendons: np.ndarray) -> tuple:
        """Sites (C, S) each tendon runs through in order (a shorter one padded with its last
        site: segments of length 0) and first (C, njnt): the first of the sites that joint j
        moves (those between it and the tip; S: none)."""
        joints = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
        if not np.all(np.isin(model.jnt_type, joints)):
            raise ValueError("statics handles hinge and slide joints only")
        paths = []
        for tendon in tendons:
            wraps = _wraps(model, tendon)
            if not np.all(model.wrap_type[wraps] == mujoco.mjtWrap.mjWRAP_SITE):
                raise ValueError("a chamber's tendon must run through sites only, or be fixed")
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

    def __call__(self, xpos: np.ndarray, anchor: np.ndarray, axis: np.ndarray) -> np.ndarray:
        """dL/dq (M, nv, C) times the gear, from the positions (M, S, 3) of ``sites`` and the
        joint anchors and axes (M, njnt, 3) at M poses.

        L = sum |x_(s+1) - x_s| over the tendon's sites, so with f_s = u_(s-1) - u_s (the unit
        directions of the segments into and out of site s), dL/dq_j = a_j . sum_s (x_s - p_j) x
        f_s over the sites that hinge j (axis a_j, anchor p_j) moves, a_j . sum_s f_s for a
        slide.  Equal to ``mj_forward``'s actuator_moment to round-off (tested); ``mj_tendon``
        would build a dense Jacobian per site, most of its cost."""
        model, n = self.model, xpos.shape[0]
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
        summed = tail[:, :, np.arange(self._paths.shape[0])[:, None], self._first]
        per_joint = np.einsum("kmcj,kmj->mjc", summed, joint)  # (M, njnt, C)
        moment = np.zeros((n, model.nv, self._paths.shape[0]))
        moment[:, model.jnt_dofadr] = per_joint * self._gear
        return moment

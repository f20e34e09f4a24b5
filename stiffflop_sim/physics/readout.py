"""The measurements one control update takes of the arm (``CCController.update``).

``ArmLayout`` (``robot``) reads the arm's state from any ``MjData``; ``Readout`` binds one
``MjData`` for a run and gives the same read-outs, flat, at a fraction of the cost: it runs 200
times per simulated second.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np

if TYPE_CHECKING:
    from stiffflop_sim.physics.layout import ArmLayout

__all__ = ["Readout"]


class Readout:
    """The measurements one control update takes of one ``MjData`` (``data``), as flat (3K,)
    vectors [L, bx, by] per module: ``ArmLayout``'s read-outs to round-off.  MjData hands out a
    new numpy view of an array on every attribute access, so the views are fetched once, here,
    for the run; the module lengths and rates are one matrix-vector product each, and the few
    angles per module are plain float arithmetic (cheaper than numpy calls on 2-vectors).
    Products are ``ndarray.dot``: the same numbers as ``@`` for a matrix and a vector (BLAS
    gemv either way), at less than half its call overhead (numpy 2.4: 0.5 against 1.2 us)."""

    def __init__(self, layout: ArmLayout, data: mujoco.MjData):
        model = layout.model
        k = layout.n_modules
        self.layout, self.data = layout, data
        self.qpos, self.qvel, self.act, self.ctrl = data.qpos, data.qvel, data.act, data.ctrl
        self.site_xpos, self.site_xmat = data.site_xpos, data.site_xmat
        self._xmat_flat = self.site_xmat.reshape(-1)
        # live views of the frames the tip needs (MjData's arrays stay where they are)
        self._base_origin = self.site_xpos[layout.base_site]
        self._base_rot_t = self.site_xmat[layout.base_site].reshape(3, 3).T
        self._tip_site = self.site_xpos[layout.tip_site]
        # per module: the base frame's 9 entries, then the tip frame's z column (3 entries)
        base = 9 * layout.module_base_sites[:, None] + np.arange(9)
        tip_z = 9 * layout.module_tip_sites[:, None] + np.array([2, 5, 8])
        self._frame_index = np.concatenate([base, tip_z], axis=1).ravel()
        # the sum of the module's slides at the L entries, 0 at the bending entries
        self._lengths = np.zeros((3 * k, model.nq))
        for i in range(k):
            self._lengths[3 * i, layout.slide_qpos[i]] = 1.0
        # d/dt [L, bx, by]: the signed sums of ``ArmLayout.bending_rates``
        self._rates = np.zeros((3 * k, model.nv))
        for i in range(k):
            for c in range(3):
                self._rates[3 * i + c, layout._rate_dofs[i, c]] = layout._rate_sign[c]
        # the bending entries are filled per update; the L entries hold L0, so that one sum
        # adds the offset L0 to L and 0 to the bending entries
        self._angles = [0.0] * (3 * k)
        self._angles[::3] = layout.rest_length.tolist()
        self._chamber_act = layout.chamber_act.ravel()

    def bending(self) -> np.ndarray:
        """``ArmLayout.bending_states``, flat (3K,)."""
        values = self._xmat_flat[self._frame_index].tolist()
        angles = self._angles
        for i in range(self.layout.n_modules):
            # R_base (row-major), then R_tip e3
            r0, r1, r2, r3, r4, r5, r6, r7, r8, vx, vy, vz = values[12 * i : 12 * i + 12]
            # c = R_base^T (R_tip e3), the tip tangent in the module base frame
            cx = r0 * vx + r3 * vy + r6 * vz
            cy = r1 * vx + r4 * vy + r7 * vz
            cz = r2 * vx + r5 * vy + r8 * vz
            lateral = math.hypot(cx, cy)
            beta = math.atan2(lateral, cz)
            scale = 1.0 if lateral < 1e-12 else beta / lateral  # beta / sin(beta) -> 1
            angles[3 * i + 1], angles[3 * i + 2] = cx * scale, cy * scale
        return self._lengths.dot(self.qpos) + np.array(angles)

    def rates(self) -> np.ndarray:
        """``ArmLayout.bending_rates``, flat (3K,)."""
        return self._rates.dot(self.qvel)

    def tip(self) -> np.ndarray:
        """``ArmLayout.tip_position``: the robot tip in the base frame, (3,) m."""
        return self._base_rot_t.dot(self._tip_site - self._base_origin)

    def chamber_pressures(self) -> np.ndarray:
        """``ArmLayout.chamber_pressures``, (K, 3) Pa."""
        return self.act[self.layout.chamber_act]

    def chamber_pressures_flat(self) -> np.ndarray:
        """``chamber_pressures``, flat (3K,)."""
        return self.act[self._chamber_act]

"""The measurements one control update takes of a batch of arms (``CCController.update``).

``ArmLayout`` (``robot``) reads one arm's state from any ``MjData``; ``Readout`` binds the
state arrays of B arms for a run, (B, ...) rows of one model's fields, and gives the same
read-outs, flat, at a fraction of the cost: it runs 200 times per simulated second.  One
``MjData`` is a batch of one (``Readout.of_data``: its arrays with a leading axis, views);
the rows of a ``mujoco.batch.Batch`` (``Readout.of_batch``) are a batch of many.

Every read-out is computed per arm in an order that does not depend on B: the products are
``np.matmul`` over a stack of matrix-vector products (one BLAS gemv per arm, the numbers of
``ndarray.dot``: tested), and the angles are plain float arithmetic per module.  So arm i's
numbers are the same to the bit whatever batch it runs in.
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
    """The measurements one control update takes of B arms, as flat (B, 3K) rows
    [L, bx, by] per module: ``ArmLayout``'s read-outs to round-off.

    ``qpos`` (B, nq), ``qvel`` (B, nv), ``act`` (B, na), ``ctrl`` (B, nu), ``site_xpos``
    (B, nsite, 3) and ``site_xmat`` (B, nsite, 9) are live arrays (views of ``MjData``'s or a
    ``Batch``'s bound rows), fetched once for a run: MjData hands out a new view on every
    attribute access.  ``ctrl`` is written through (``FeedbackLoop``).  ``data``: the MjData
    of a batch of one (``of_data``), else None.
    """

    def __init__(self, layout: ArmLayout, qpos, qvel, act, ctrl, site_xpos, site_xmat, data=None):
        model = layout.model
        k = layout.n_modules
        self.layout, self.data = layout, data
        self.qpos, self.qvel, self.act, self.ctrl = qpos, qvel, act, ctrl
        self.site_xpos, self.site_xmat = site_xpos, site_xmat
        self.n_arms = qpos.shape[0]
        n_arms = self.n_arms
        # live views of the frames the tip needs
        self._base_origin = site_xpos[:, layout.base_site]
        self._base_rot_t = site_xmat[:, layout.base_site].reshape(-1, 3, 3).transpose(0, 2, 1)
        self._tip_site = site_xpos[:, layout.tip_site]
        # per module: the base frame's 9 entries, then the tip frame's z column (3 entries)
        base = 9 * layout.module_base_sites[:, None] + np.arange(9)
        tip_z = 9 * layout.module_tip_sites[:, None] + np.array([2, 5, 8])
        frames = np.concatenate([base, tip_z], axis=1).ravel()
        frame_rows = site_xmat.reshape(n_arms, -1)
        if not np.shares_memory(frame_rows, site_xmat):  # a copy would not follow the arm
            raise ValueError("site_xmat's rows must be contiguous (MjData's, a Batch's)")
        self._frames = _Rows(frame_rows, frames)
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
        self._angles = [0.0] * (3 * k * n_arms)
        self._angles[::3] = layout.rest_length.tolist() * n_arms
        self._chamber_act = _Rows(act, layout.chamber_act.ravel())
        self._chamber_ctrl = _Rows(ctrl, layout.chamber_ctrl)

    @classmethod
    def of_data(cls, layout: ArmLayout, data: mujoco.MjData) -> Readout:
        """One ``MjData`` as a batch of one: its arrays as (1, ...) views."""
        return cls(
            layout,
            data.qpos[None],
            data.qvel[None],
            data.act[None],
            data.ctrl[None],
            data.site_xpos[None],
            data.site_xmat[None],
            data=data,
        )

    @classmethod
    def of_batch(cls, layout: ArmLayout, batch) -> Readout:
        """The rows of a ``mujoco.batch.Batch`` of ``layout``'s model (``Batch.bind``)."""
        return cls(layout, *(batch.bind(name) for name in _FIELDS))

    def bending(self) -> np.ndarray:
        """``ArmLayout.bending_states``, flat (B, 3K)."""
        values = self._frames.read().ravel().tolist()
        angles = self._angles
        for i in range(len(angles) // 3):  # every module of every arm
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
        lengths = np.matmul(self._lengths, self.qpos[:, :, None])[:, :, 0]
        return lengths + np.array(angles).reshape(self.n_arms, -1)

    def rates(self) -> np.ndarray:
        """``ArmLayout.bending_rates``, flat (B, 3K)."""
        return np.matmul(self._rates, self.qvel[:, :, None])[:, :, 0]

    def tip(self) -> np.ndarray:
        """``ArmLayout.tip_position``: the robot tip in the base frame, (B, 3) m."""
        offset = (self._tip_site - self._base_origin)[:, :, None]
        return np.matmul(self._base_rot_t, offset)[:, :, 0]

    def write_valves(self, valve: np.ndarray) -> None:
        """Write the valve commands (B, 3K) Pa into every arm's ``ctrl`` (``chamber_ctrl``)."""
        self._chamber_ctrl.write(valve)

    def chamber_pressures(self) -> np.ndarray:
        """``ArmLayout.chamber_pressures``, (B, K, 3) Pa."""
        return self.act[:, self.layout.chamber_act]

    def chamber_pressures_flat(self) -> np.ndarray:
        """``chamber_pressures``, flat (B, 3K)."""
        return self._chamber_act.read()


class _Rows:
    """The columns ``columns`` of every row of a live (B, n) array, read and written in one
    call: through its flat view where the rows are contiguous (MjData's arrays, a batch of
    one; cheaper), else by fancy indexing (a ``Batch``'s state rows, a stride apart)."""

    def __init__(self, rows: np.ndarray, columns: np.ndarray):
        self.rows, self.columns = rows, np.asarray(columns)
        flat = rows.reshape(-1)
        self.flat = flat if np.shares_memory(flat, rows) else None
        if self.flat is not None:
            self.index = (rows.shape[1] * np.arange(rows.shape[0])[:, None] + columns).ravel()
        self.shape = (rows.shape[0], self.columns.size)

    def read(self) -> np.ndarray:
        if self.flat is not None:
            return self.flat.take(self.index).reshape(self.shape)
        return self.rows[:, self.columns]

    def write(self, values: np.ndarray) -> None:
        if self.flat is not None:
            self.flat.put(self.index, values)
        else:
            self.rows[:, self.columns] = values


# the fields a ``Readout`` binds, in its arguments' order
_FIELDS = ("qpos", "qvel", "act", "ctrl", "site_xpos", "site_xmat")

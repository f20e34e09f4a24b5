"""Run-time state of the jamming: which modules are locked, where, and the inputs that hold them.

When a module's stiffening input v rises above 0, its joints' positions q_L are taken as the
locked shape; while v > 0 the jamming actuators (``actuators.py``) add (k(v) - 1) times the
joints' own stiffness and damping around q_L; at v = 0 the module is released.

The controller also needs the locked module's extra load: moving a module locked at reference
bending s_L to s needs k(v) times the elastic pressure change of the unjammed module, so the
feed-forward gains (k(v) - 1) (P(s) - P(s_L)) (``extra``), where P is the chamber map.  At the
instant of locking this is 0: engaging the jamming does not move the arm.
"""

from __future__ import annotations

import numpy as np

from stiffflop_sim.errors import UserInputError
from stiffflop_sim.params import JammingParams
from stiffflop_sim.physics.layout import ArmLayout

__all__ = ["JamLock"]


class JamLock:
    """Lock state per module; ``update`` each control instant, then ``write`` the ctrl."""

    def __init__(self, layout: ArmLayout):
        self.layout = layout
        # k_max as the model encodes it (the jam gain's ctrl upper bound is k_max - 1)
        self.params = JammingParams(k_max=layout.max_stiffness_ratio)
        self.reset()

    def reset(self) -> None:
        k = self.layout.n_modules
        n = 0 if self.layout.jam_qpos is None else self.layout.jam_qpos.shape[1]
        self.locked = np.zeros(k, dtype=bool)
        self.q_lock = np.zeros((k, n))  # joint positions when locking began
        self.p_lock = np.zeros((k, 3))  # the elastic feed-forward pressures then
        self.ratio = np.ones(k)  # k(v) now
        self.engaged = False  # is any module locked (locked.any(), as a plain bool)
        self._written = False  # whether the jam ctrl holds non-zero values

    def update(self, qpos: np.ndarray, v: np.ndarray, p_elastic: np.ndarray):
        """Lock or release the modules for inputs ``v`` (K,) at the arm's joint positions
        ``qpos`` (nq,) (``MjData.qpos``, or a batch's row of it); returns (k(v) (K,), extra
        (K, 3)) Pa, the feed-forward that the locked modules' added stiffness needs."""
        if not self.engaged and not v.any():  # v >= 0: nothing on, nothing was locked
            return self.ratio, 0.0
        on = v > 0.0
        if not self.layout.has_jamming:
            raise UserInputError("this model has no jamming actuators (m{i}_j{j}_*_jam)")
        start = on & ~self.locked
        if start.any():
            self.q_lock[start] = qpos[self.layout.jam_qpos[start]]
            self.p_lock[start] = p_elastic[start]
        self.locked = on
        self.engaged = bool(on.any())
        self.ratio = self.params.stiffness_ratio(np.where(on, v, 0.0))  # 1 where released
        extra = (self.ratio - 1.0)[:, None] * (p_elastic - self.p_lock)
        return self.ratio, extra

    def write(self, ctrl: np.ndarray) -> None:
        """The jamming actuators' ctrl: u = k(v) - 1 and h = u q_L per joint."""
        if self.layout.jam_gain is None or (not self.engaged and not self._written):
            return
        u = self.ratio - 1.0
        ctrl[self.layout.jam_gain] = u[:, None]
        ctrl[self.layout.jam_hold] = u[:, None] * self.q_lock
        self._written = self.engaged

"""The run-time loop of ``controller.CCController``: its feedback state and ``update``, the
feedback law of the ``controller`` module docstring at one control instant.

``update`` runs 200 times per simulated second, between control periods of physics steps that
evict what it touched from the caches, so it does as little as it can: one tuple of the
reference's arrays fetched per reference (``_bind``), flat (3K,) views of the states, the
measurements of ``layout.Readout``, a few matrix-vector products; a run whose schedule never
jams skips the jamming's terms (``_update_jamming`` has them).
"""

from __future__ import annotations

import mujoco
import numpy as np

from stiffflop_sim.control.reference import Reference

__all__ = ["FeedbackLoop"]


class FeedbackLoop:
    """``CCController``'s run-time part (a mixin: it reads the controller's gains, layout,
    chamber limits and lag, set by ``CCController.__init__``)."""

    def reset(self) -> None:
        """Zero the feedback state (integrators, tip trim, rate filter) and the counters, and
        forget the reference that ``update`` last bound (``_bind``)."""
        k3 = 3 * self.layout.n_modules
        # one buffer [z_tip | z_int | e | rate_f] (e: the update's module-state error), so that
        # z_tip + z_int + kp e - kd rate_f is one product with ``_mix``
        self._state = np.zeros(4 * k3)
        self._z_tip_flat, self._z_int_flat = self._state[:k3], self._state[k3 : 2 * k3]
        self._err, self._rate_f_flat = self._state[2 * k3 : 3 * k3], self._state[3 * k3 :]
        self.z_tip, self.z_int, self.rate_f = (
            v.reshape(-1, 3) for v in (self._z_tip_flat, self._z_int_flat, self._rate_f_flat)
        )
        self._views = (self._z_tip_flat, self._z_int_flat, self._rate_f_flat, self._err)
        eye = np.eye(k3)
        self._mix = np.hstack([eye, eye, self.gains.kp * eye, -self.gains.kd * eye])
        self._zeros = np.zeros(k3)
        self._plan = None
        self.saturated_updates = 0
        self.jamming.reset()

    def run_data(self) -> mujoco.MjData:
        """The MjData that runs of this controller step (``run.simulate.run``): made
        once (~0.7 ms, a few % of a rollout's overhead) and reset by each run, which
        ``mj_resetData`` leaves as a new one (tested); a run keeps nothing of it."""
        if self._run_data is None:
            self._run_data = mujoco.MjData(self.model)
        return self._run_data

    def _bind(self, ref: Reference) -> tuple:
        """What ``update`` needs of ``ref`` beyond its rows, computed once for all its instants:
        the drive p_ff + kd G ds_ref/dt (M, 3K) (the feed-forward and the part of the feedback
        that the reference alone sets), the tip trim's gain ki_tip dt J^+ (M, 3K, 3), whether
        the schedule jams any module at any instant, and the rows ``update`` reads, fetched
        once (one tuple to unpack instead of attribute look-ups at every update, which a
        control period of physics steps has evicted from the caches).  ``update`` reads a
        reference as it was when first seen after a ``reset``."""
        g = self.gains
        drive = ref.p_ff_flat + g.kd * (ref.gain_block @ ref.rate_flat[:, :, None])[:, :, 0]
        trim_gain = (g.ki_tip * self.control_period) * ref.tip_pinv_flat
        jams = bool(ref.stiffness.any())
        rows = (ref.tip, ref.bending_flat, ref.gain_block, ref.gain_inv_block)
        self._plan = (ref, ref.times.size - 1, drive, trim_gain, jams, *rows)
        return self._plan

    def update(self, data: mujoco.MjData, ref: Reference, n: int) -> np.ndarray:
        """The valve commands (K, 3) Pa at control instant ``n`` (clamped to the last one),
        written into ``data.ctrl`` with the jamming inputs; returns the commands.

        It runs at every control instant, so it works on flat (3K,) views of the (K, 3) states,
        the reference's block-diagonal matrices, the per-reference arrays of ``_bind`` and
        ``data``'s arrays fetched once per run (``layout.Readout``): a few matrix-vector
        products (``ndarray.dot``: ``@``'s numbers at less call overhead, ``Readout``).  A run
        whose schedule never jams takes the path here, without the jamming's terms (their
        products by 1 and 0 left out: the same numbers); one that may jam, ``_update_jamming``.
        """
        plan = self._plan
        if plan is None or plan[0] is not ref:
            plan = self._bind(ref)
        _, last, drive, trim_gain, jams, tip_ref, bending_ref, gain, gain_inv = plan
        if n > last:
            n = last
        read = self._readout
        if read is None or read.data is not data:
            read = self._readout = self.layout.readout(data)
        if jams or self.jamming.engaged:
            return self._update_jamming(read, ref, n, drive, trim_gain)
        z_tip, z_int, rate_f, err = self._views
        np.subtract(bending_ref[n] + z_tip, read.bending(), out=err)
        # first-order low-pass on the measured rate: keeps the D term off the chain's
        # fast internal modes, which a 200 Hz zero-order hold would otherwise excite
        rate_f += self._blend * (read.rates() - rate_f)
        # p_ff + G (z_tip + z_int + kp e + kd (ds_ref/dt - rate_f))
        pressures = drive[n] + gain[n].dot(self._mix.dot(self._state))
        clipped = np.minimum(np.maximum(pressures, self._zeros), self._p_max)  # np.clip, cheaper
        if clipped.tolist() != pressures.tolist():  # (clipped != pressures).any(), cheaper
            # back-calculation anti-windup: what the clip removed, mapped back to state
            # units, bleeds out of the integrator with time constant antiwindup_time
            g = self.gains
            excess = gain_inv[n].dot(clipped - pressures)
            z_int += self.control_period * (g.ki * err + excess / g.antiwindup_time)
            self.saturated_updates += 1
        else:
            z_int += self._ki_dt * err
            # the tip loop trims small residuals; its authority is bounded (the tip is read
            # only here: nothing has moved since the update began)
            z_tip += trim_gain[n].dot(tip_ref[n] - read.tip())
            np.maximum(z_tip, self._neg_trim_flat, out=z_tip)  # np.clip, cheaper
            np.minimum(z_tip, self._trim_flat, out=z_tip)
        valve = self._through_lag(read, clipped) if self.pneumatic_lag else clipped
        read.ctrl[self._chamber_ctrl] = valve
        return valve.reshape(-1, 3)

    def _update_jamming(self, read, ref: Reference, n: int, drive, trim_gain) -> np.ndarray:
        """``update`` of a run whose schedule may jam: the jamming's stiffness ratio k(v) on
        the feedback, its locked modules' extra load, and integrators that hold still while
        their module is locked."""
        g = self.gains
        dt = self.control_period
        jam = self.jamming
        ratio, p_jam = jam.update(read.data, ref.stiffness[n], ref.p_elastic[n])
        engaged = jam.engaged  # a jammed module is k(v) times stiffer, and holds still
        z_tip, z_int, rate_f, err = self._views
        tip_err = ref.tip[n] - read.tip()
        np.subtract(ref.bending_flat[n] + z_tip, read.bending(), out=err)
        rate_f += self._blend * (read.rates() - rate_f)  # as in ``update``
        gain = ref.gain_block[n]
        if engaged:  # k(v) times the feedback, and the locked modules' extra load
            feedback = np.repeat(ratio, 3) * (g.kp * err + g.kd * (ref.rate_flat[n] - rate_f))
            pressures = ref.p_ff_flat[n] + p_jam.reshape(-1) + gain.dot(z_tip + z_int + feedback)
        else:
            pressures = drive[n] + gain.dot(self._mix.dot(self._state))
        clipped = np.minimum(np.maximum(pressures, self._zeros), self._p_max)
        # a locked module's integrators hold still (all free: the products by 1 left out)
        free = np.repeat(~jam.locked, 3) if engaged else 1.0
        if clipped.tolist() != pressures.tolist():
            excess = ref.gain_inv_block[n].dot(clipped - pressures)
            z_int += free * (dt * (g.ki * err + excess / g.antiwindup_time))
            self.saturated_updates += 1
        else:
            z_int += free * ((dt * g.ki) * err) if engaged else (dt * g.ki) * err  # exact
            if not engaged:  # the tip loop trims small residuals; its authority is bounded
                z_tip += trim_gain[n].dot(tip_err)
                np.maximum(z_tip, self._neg_trim_flat, out=z_tip)
                np.minimum(z_tip, self._trim_flat, out=z_tip)
        valve = self._through_lag(read, clipped) if self.pneumatic_lag else clipped
        read.ctrl[self._chamber_ctrl] = valve
        jam.write(read.ctrl)
        return valve.reshape(-1, 3)

    def _through_lag(self, read, pressures: np.ndarray) -> np.ndarray:
        """The valve commands (3K,) whose lagged chamber pressures reach ``pressures`` (3K,)
        (module docstring; ``update`` calls it only with ``pneumatic_lag``)."""
        valve = (pressures - self._lag_flat * read.chamber_pressures_flat()) / self._lag_gain
        return np.minimum(np.maximum(valve, self._zeros), self._p_max)  # np.clip, cheaper

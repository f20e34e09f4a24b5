"""The run-time loop of ``controller.CCController``: its feedback state and ``update``, the
feedback law of the ``controller`` module docstring at one control instant, for a batch of
arms.

``FeedbackLoop`` owns that state (integrators z_tip and z_int, the filtered rate, the jamming
locks, the saturation counters), one row per arm of a batch of B, and the constants the law
needs, all set from the explicit arguments of its ``__init__``; the controller holds one and
forwards ``reset`` and ``update``.  A single run is a batch of one: ``update(data, ref, n)``
reads one ``MjData`` (``Readout.of_data``); ``update_batch(read, refs, n)`` the rows of many
(``Readout.of_batch``: a ``mujoco.batch.Batch``), each arm with its own reference.

Every operation is per arm in an order that does not depend on B: elementwise arithmetic,
``np.matmul`` over stacks of matrix-vector products (one BLAS gemv per arm, the numbers of
``ndarray.dot``), and the saturation branch chosen per arm.  So an arm's commands are the same
to the bit whatever batch it runs in (``tests/run/test_batch.py``), and a batch of one gave the
numbers of the loop as it was before it had a batch axis, to the bit (checked on experiment
rollouts, a recorded sweep and a jamming run when it was written: ``docs/batched_rollouts.md``).

``update`` runs 200 times per simulated second, between control periods of physics steps that
evict what it touched from the caches, so it does as little as it can: the references' arrays
stacked once per batch of references (``_bind``), flat (B, 3K) views of the states, the
measurements of ``layout.Readout``, a few stacked matrix-vector products, a branch's work
skipped where no arm takes it; a batch whose schedules never jam skips the jamming's terms
(``_update_jamming`` has them).
"""

from __future__ import annotations

import collections

import mujoco
import numpy as np

from stiffflop_sim.control.gains import ControllerGains
from stiffflop_sim.control.jamming import JamLock
from stiffflop_sim.control.reference import Reference
from stiffflop_sim.physics.layout import ArmLayout
from stiffflop_sim.physics.readout import Readout

__all__ = ["FeedbackLoop"]


class _Plan:
    """What ``update`` needs of a batch's references beyond their rows, computed once for all
    their instants and stacked along the batch axis (B, M, ...), M the longest reference's
    instants (a shorter one's last row repeated: its instants clamp to its last):

    - ``drive``: p_ff + kd G ds_ref/dt (B, M, 3K), the feed-forward and the part of the
      feedback that the reference alone sets;
    - ``trim_gain``: the tip trim's gain ki_tip dt J^+ (B, M, 3K, 3);
    - ``tip``, ``setpoint``, ``gain``, ``gain_inv``: the rows ``update`` reads;
    - ``jams``: whether any arm's schedule jams any module at any instant; the jamming's rows
      (``stiffness``, ``p_elastic``, ``p_ff``, ``rate``) are stacked only then.
    """

    def __init__(self, refs: tuple, gains: ControllerGains, control_period: float):
        self.refs = refs
        self.last = max(ref.times.size for ref in refs) - 1
        size = self.last + 1

        def stacked(rows):
            return _stacked(rows, size)

        self.drive = stacked(
            [
                ref.p_ff_flat + gains.kd * (ref.gain_block @ ref.rate_flat[:, :, None])[:, :, 0]
                for ref in refs
            ]
        )
        self.trim_gain = stacked(
            [(gains.ki_tip * control_period) * ref.tip_pinv_flat for ref in refs]
        )
        self.tip = stacked([ref.tip for ref in refs])
        self.setpoint = stacked([ref.setpoint_flat for ref in refs])
        self.gain = stacked([ref.gain_block for ref in refs])
        self.gain_inv = stacked([ref.gain_inv_block for ref in refs])
        self.jams = any(bool(ref.stiffness.any()) for ref in refs)
        if self.jams:
            self.stiffness = stacked([ref.stiffness for ref in refs])
            self.p_elastic = stacked([ref.p_elastic for ref in refs])
            self.p_ff = stacked([ref.p_ff_flat for ref in refs])
            self.rate = stacked([ref.rate_flat for ref in refs])


def _stacked(rows: list, size: int) -> np.ndarray:
    """Per-arm arrays (M_i, ...) as one (B, size, ...) array, each padded with its last row;
    a batch of one of full length is a view."""
    if len(rows) == 1 and rows[0].shape[0] == size:
        return rows[0][None]
    out = np.empty((len(rows), size) + rows[0].shape[1:])
    for b, row in enumerate(rows):
        out[b, : row.shape[0]] = row
        out[b, row.shape[0] :] = row[-1]
    return out


class FeedbackLoop:
    """The feedback state of B arms of K modules and the law that updates it, one control
    instant at a time (``update``, ``update_batch``).

    - ``layout``: the arm's modules and actuators (the measurements, the ctrl entries);
    - ``gains``: the feedback gains (kp, ki, kd, ki_tip, the anti-windup time, the rate
      filter, the tip trim's bounds, ``lag_compensation``);
    - ``control_period``: s, the time between two updates (a whole number of physics steps);
    - ``max_pressure``: (K, 3) Pa (or broadcastable to it), the valves' range [0, p_max];
    - ``chamber_lag``: (K, 3) s, the chambers' pneumatic time constants tau_p (0: no lag);
      with ``gains.lag_compensation`` and any tau_p > 0, the valve gets the command whose
      lagged pressure reaches the law's at the end of the control period;
    - ``delay_updates``: the valves' dead time in control periods (``pneumatic.delay``,
      rounded): a command reaches ``ctrl`` that many updates after it was computed (the
      valves hold what ``ctrl`` had before the run until then); the law does not predict it.

    Public state, per arm (B, K, 3) views of one buffer that ``reset`` zeroes: ``z_tip`` (tip
    trim), ``z_int`` (integrator), ``rate_f`` (filtered measured rate), in bending-vector
    units [m, rad, rad]; ``saturated`` (B,), the updates whose command the valve range clipped
    (``saturated_updates``: a batch of one's, as an int); ``locks``, the jamming locks
    (``jamming.JamLock``, one per arm; ``jamming``: a batch of one's).
    """

    def __init__(
        self,
        layout: ArmLayout,
        gains: ControllerGains,
        *,
        control_period: float,
        max_pressure: np.ndarray,
        chamber_lag: np.ndarray,
        delay_updates: int = 0,
    ):
        k = layout.n_modules
        if (
            isinstance(delay_updates, bool)
            or not isinstance(delay_updates, int)
            or delay_updates < 0
        ):
            raise ValueError(f"delay_updates={delay_updates!r}; must be an integer >= 0")
        self.delay_updates = delay_updates
        self.layout, self.gains, self.control_period = layout, gains, control_period
        # the rate filter's weight per control period (first-order low-pass, rate_filter s)
        self.blend = control_period / (gains.rate_filter + control_period)
        self.p_max = np.broadcast_to(max_pressure, (k, 3)).ravel()  # (3K,) Pa
        # the lag a = exp(-dt / tau_p) per chamber (0 where tau_p = 0: no lag to invert)
        tau_p = np.asarray(chamber_lag, dtype=float)
        lag = np.where(tau_p > 0, np.exp(-control_period / np.maximum(tau_p, 1e-300)), 0)
        self.pneumatic_lag = bool((tau_p > 0).any()) and gains.lag_compensation
        self._lag_flat, self._lag_gain = lag.ravel(), (1.0 - lag).ravel()
        trim = np.array([gains.tip_trim_length, gains.tip_trim_bend, gains.tip_trim_bend])
        self._trim_flat = np.tile(trim, k)  # (3K,) [m, rad, rad], the tip trim's bounds
        self._neg_trim_flat = -self._trim_flat
        self._ki_dt = control_period * gains.ki  # the integral's step, (dt * ki) * e
        self._chamber_ctrl = layout.chamber_ctrl
        k3 = 3 * k
        eye = np.eye(k3)
        # [z_tip | z_int | e | rate_f] -> z_tip + z_int + kp e - kd rate_f, one product
        self._mix = np.hstack([eye, eye, gains.kp * eye, -gains.kd * eye])
        self._zeros = np.zeros(k3)
        self._readout = None  # layout.Readout of the MjData that ``update`` last saw
        self.reset()

    def reset(self, n_arms: int = 1) -> None:
        """Zero the feedback state (integrators, tip trim, rate filter) and the counters of a
        batch of ``n_arms`` arms, and forget the references that ``update`` last bound
        (``_bind``)."""
        k3 = 3 * self.layout.n_modules
        self.n_arms = int(n_arms)
        # one buffer per arm [z_tip | z_int | e | rate_f] (e: the update's module-state
        # error), so that z_tip + z_int + kp e - kd rate_f is one product with ``_mix``
        self._state = np.zeros((self.n_arms, 4 * k3))
        self._z_tip, self._z_int = self._state[:, :k3], self._state[:, k3 : 2 * k3]
        self._err, self._rate_f = self._state[:, 2 * k3 : 3 * k3], self._state[:, 3 * k3 :]
        self._state_column = self._state[:, :, None]  # the buffer as (B, 12K, 1) columns
        self.z_tip, self.z_int, self.rate_f = (
            v.reshape(self.n_arms, -1, 3) for v in (self._z_tip, self._z_int, self._rate_f)
        )
        self._plan = None
        self.saturated = np.zeros(self.n_arms, dtype=np.int64)
        self.locks = [JamLock(self.layout) for _ in range(self.n_arms)]
        self._in_flight = None  # the commands on their way (``delay_updates`` of them)

    @property
    def jamming(self) -> JamLock:
        """A batch of one's jamming lock."""
        (lock,) = self.locks
        return lock

    @property
    def saturated_updates(self) -> int:
        """A batch of one's saturated updates (``saturated``); a run may set it back to 0."""
        (count,) = self.saturated
        return int(count)

    @saturated_updates.setter
    def saturated_updates(self, value: int) -> None:
        self.saturated[:] = value

    def _bind(self, refs: tuple) -> _Plan:
        """The batch's plan for ``refs``, one reference per arm (``_Plan``).  ``update`` reads
        a reference as it was when first seen after a ``reset``."""
        if len(refs) != self.n_arms:
            raise ValueError(
                f"{len(refs)} references for a loop reset for {self.n_arms} arms; reset it "
                "with the batch's size first"
            )
        self._plan = _Plan(refs, self.gains, self.control_period)
        return self._plan

    def update(self, data: mujoco.MjData, ref: Reference, n: int) -> np.ndarray:
        """The valve commands (K, 3) Pa of a batch of one at control instant ``n`` of ``ref``
        (clamped to its last), written into ``data.ctrl`` with the jamming inputs; returns
        the commands (``update_batch``'s row)."""
        plan = self._plan
        if plan is None or plan.refs[0] is not ref:
            plan = self._bind((ref,))
        read = self._readout
        if read is None or read.data is not data:
            read = self._readout = self.layout.readout(data)
        return self._update(read, plan, n)[0].reshape(-1, 3)

    def update_batch(self, read: Readout, refs: tuple, n: int) -> np.ndarray:
        """The valve commands (B, 3K) Pa of the batch ``read`` at control instant ``n`` of
        each arm's reference ``refs[b]`` (clamped to its last), written into ``read.ctrl``
        with the jamming inputs.  Pass the same tuple at every instant of a run: the plan is
        kept while it is that tuple."""
        plan = self._plan
        if plan is None or plan.refs is not refs:
            plan = self._bind(refs)
        return self._update(read, plan, n)

    def _update(self, read: Readout, plan: _Plan, n: int) -> np.ndarray:
        """The law at instant ``n`` for every arm (module docstring): the unjammed path, or,
        where any arm's schedule may jam, ``_update_jamming``."""
        if n > plan.last:
            n = plan.last
        if plan.jams or any(lock.engaged for lock in self.locks):
            return self._update_jamming(read, plan, n)
        z_tip, rate_f, err = self._z_tip, self._rate_f, self._err
        np.subtract(plan.setpoint[:, n] + z_tip, read.bending(), out=err)
        # first-order low-pass on the measured rate: keeps the D term off the chain's
        # fast internal modes, which a 200 Hz zero-order hold would otherwise excite
        rate_f += self.blend * (read.rates() - rate_f)
        # p_ff + G (z_tip + z_int + kp e + kd (ds_ref/dt - rate_f))
        mixed = np.matmul(self._mix, self._state_column)
        pressures = plan.drive[:, n] + np.matmul(plan.gain[:, n], mixed)[:, :, 0]
        clipped = np.minimum(np.maximum(pressures, self._zeros), self.p_max)  # np.clip, cheaper
        self._integrate(read, plan, n, err, pressures, clipped, None, None)
        return self._send(read, clipped)

    def _integrate(self, read, plan, n, err, pressures, clipped, free, trims) -> None:
        """The integrators' step, per arm.  Where the valve range clipped the command:
        back-calculation anti-windup, what the clip removed mapped back to state units bleeds
        out of the integrator with time constant antiwindup_time.  Elsewhere the integral's
        step, and the tip loop's trim of small residuals, its authority bounded (the tip is
        read only here: nothing has moved since the update began), on the arms ``trims``
        (B,) bool (None: all).  ``free`` (B, 3K): 1 per state entry, 0 where a locked module's
        integrators hold still (None: none locked)."""
        z_tip, z_int = self._z_tip, self._z_int
        g = self.gains
        saturated = None
        if clipped.tolist() != pressures.tolist():  # (clipped != pressures).any(), cheaper
            saturated = (clipped != pressures).any(axis=1)
            excess = np.matmul(plan.gain_inv[:, n], (clipped - pressures)[:, :, None])[:, :, 0]
            wound = self.control_period * (g.ki * err + excess / g.antiwindup_time)
            held = z_int + (wound if free is None else free * wound)
            self.saturated += saturated
            if saturated.all():
                z_int[:] = held
                return
        step = self._ki_dt * err
        tip_err = (plan.tip[:, n] - read.tip())[:, :, None]
        trimmed = z_tip + np.matmul(plan.trim_gain[:, n], tip_err)[:, :, 0]
        np.maximum(trimmed, self._neg_trim_flat, out=trimmed)  # np.clip, cheaper
        np.minimum(trimmed, self._trim_flat, out=trimmed)
        if saturated is None:  # no arm clipped
            z_int += step if free is None else free * step
        else:
            z_int[:] = np.where(
                saturated[:, None], held, z_int + (step if free is None else free * step)
            )
        trim = trims if saturated is None else (~saturated if trims is None else ~saturated & trims)
        if trim is None:
            z_tip[:] = trimmed
        else:
            z_tip[:] = np.where(trim[:, None], trimmed, z_tip)

    def _update_jamming(self, read: Readout, plan: _Plan, n: int) -> np.ndarray:
        """``update`` of a batch whose schedules may jam: the jamming's stiffness ratio k(v)
        on the feedback of each arm with a locked module, its locked modules' extra load, and
        integrators that hold still while their module is locked (each arm's ``JamLock``)."""
        g = self.gains
        b_arms, k = self.n_arms, self.layout.n_modules
        ratio, p_jam = np.ones((b_arms, k)), np.zeros((b_arms, 3 * k))
        free = np.ones((b_arms, 3 * k))
        engaged = np.zeros(b_arms, dtype=bool)
        for b, lock in enumerate(self.locks):
            r, extra = lock.update(read.qpos[b], plan.stiffness[b, n], plan.p_elastic[b, n])
            if lock.engaged:  # a jammed module is k(v) times stiffer, and holds still
                engaged[b] = True
                ratio[b], p_jam[b] = r, np.reshape(extra, -1)
                free[b] = np.repeat(~lock.locked, 3)
        z_tip, z_int, rate_f, err = self._z_tip, self._z_int, self._rate_f, self._err
        np.subtract(plan.setpoint[:, n] + z_tip, read.bending(), out=err)
        rate_f += self.blend * (read.rates() - rate_f)  # as in ``update``
        gain = plan.gain[:, n]
        mixed = np.matmul(self._mix, self._state_column)
        pressures = plan.drive[:, n] + np.matmul(gain, mixed)[:, :, 0]
        if engaged.any():  # k(v) times the feedback, and the locked modules' extra load
            feedback = np.repeat(ratio, 3, axis=1) * (
                g.kp * err + g.kd * (plan.rate[:, n] - rate_f)
            )
            drive = (z_tip + z_int + feedback)[:, :, None]
            locked = plan.p_ff[:, n] + p_jam + np.matmul(gain, drive)[:, :, 0]
            pressures = np.where(engaged[:, None], locked, pressures)
        clipped = np.minimum(np.maximum(pressures, self._zeros), self.p_max)
        locked = engaged.any()  # a locked module's integrators hold still, and no arm's trim
        self._integrate(
            read,
            plan,
            n,
            err,
            pressures,
            clipped,
            free if locked else None,
            ~engaged if locked else None,
        )
        valve = self._send(read, clipped)
        for b, lock in enumerate(self.locks):
            lock.write(read.ctrl[b])
        return valve

    def _send(self, read: Readout, clipped: np.ndarray) -> np.ndarray:
        """The valve commands (B, 3K) of the law's pressures ``clipped``: through the lag's
        inverse and the dead time where the arm has them, written into ``read.ctrl``."""
        valve = self._through_lag(read, clipped) if self.pneumatic_lag else clipped
        if self.delay_updates:
            valve = self._delayed(read, valve)
        read.write_valves(valve)
        return valve

    def _delayed(self, read: Readout, valve: np.ndarray) -> np.ndarray:
        """The commands of ``delay_updates`` updates ago (B, 3K), ``valve`` put on its way:
        the first updates of a run send what ``ctrl`` held before it."""
        if self._in_flight is None:
            held = np.array(read.ctrl[:, self._chamber_ctrl], dtype=float)
            self._in_flight = collections.deque([held] * self.delay_updates)
        self._in_flight.append(valve)
        return self._in_flight.popleft()

    def _through_lag(self, read: Readout, pressures: np.ndarray) -> np.ndarray:
        """The valve commands (B, 3K) whose lagged chamber pressures reach ``pressures``
        (B, 3K) (module docstring; ``update`` calls it only with ``pneumatic_lag``)."""
        valve = (pressures - self._lag_flat * read.chamber_pressures_flat()) / self._lag_gain
        return np.minimum(np.maximum(valve, self._zeros), self.p_max)  # np.clip, cheaper

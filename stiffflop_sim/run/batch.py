"""Many controlled runs of one arm at once: B trajectories stepped as one ``mujoco.batch.Batch``
with one batched controller update per control instant, each arm's ``trace`` to the bit.

``trace_batch`` runs what ``simulate.trace`` runs, for B trajectories together:

- before any physics (``start``): each arm's checks; every arm's feasibility projection as
  one batch (``CCController.make_feasible_many``: each arm's numbers alone, kept for its own
  references); each arm's settle hold, static start and movement reference;
- then, for all arms at once: the reset to the keyframe, the static starts written and
  forwarded, the settle, and the movement, each control instant one
  ``FeedbackLoop.update_batch`` (its numbers per arm do not depend on the batch: the feedback
  module's docstring) and the physics of every running arm stepped in C on ``nthread``
  threads (``Batch.step``: the numbers of ``mj_step`` on one ``MjData``, at any thread
  count).  The tip is read from the first step's forward pass after each update, as
  ``trace`` reads it.

An arm that diverges stops there (its outcome a ``SimulationUnstableError``), and one whose
start is infeasible never starts (an ``InfeasibleTargetError``); the others run on, the same
to the bit.  Bad input (``UserInputError``) is refused for the whole batch before anything runs.
Arms that do not jam step with the jamming actuators disabled (``start.jamming_disabled``; per
simulation where the batch mixes them), which leaves their numbers as they were.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence

import mujoco
import mujoco.batch
import numpy as np

from stiffflop_sim.control.controller import CCController
from stiffflop_sim.errors import InfeasibleTargetError, SimulationUnstableError, UserInputError
from stiffflop_sim.model.actuators import JAMMING_GROUP
from stiffflop_sim.physics.readout import Readout
from stiffflop_sim.run import start
from stiffflop_sim.run.record import BAD_STATE, ControlTrace, record_sites, tips_in_base
from stiffflop_sim.run.start import RunOptions
from stiffflop_sim.run.trajectory import Trajectory

__all__ = ["trace_batch"]

# ``record.BAD_STATE`` as indices into a batch's (nsim, mjNWARNING, 2) warning counters
_BAD_WARNINGS = [int(w) for w in BAD_STATE]

Outcome = ControlTrace | SimulationUnstableError | InfeasibleTargetError


def trace_batch(
    controller: CCController,
    trajectories: Sequence[Trajectory],
    options: RunOptions = RunOptions(),
    *,
    nthread: int | None = None,
) -> list[Outcome]:
    """Each trajectory's ``simulate.trace`` on ``controller``'s arm, to the bit, run together
    (module docstring), the physics on ``nthread`` threads (None: one per core, at most one
    per arm).  Returns one outcome per trajectory, in order: its ``ControlTrace``, or the
    ``SimulationUnstableError`` or ``InfeasibleTargetError`` its ``trace`` would raise.  The
    summaries' ``wall_time_s`` is the batch's.  Raises ``UserInputError`` for bad input."""
    ctl = controller
    model = ctl.model
    if len(trajectories) == 0:
        raise UserInputError("trace_batch needs at least one trajectory")
    if nthread is not None and (
        isinstance(nthread, bool) or not isinstance(nthread, int) or nthread < 1
    ):
        raise UserInputError(f"nthread={nthread!r}; allowed: an integer >= 1 (or None)")
    outcomes: list = [None] * len(trajectories)
    inputs = [
        start.checked(ctl, trajectory, options, tip_shift=False) for trajectory in trajectories
    ]
    for x in inputs:
        start.check_memory(model, ctl, x.n_steps, x.duration, False)
    # every arm's projection in one batch, kept for its own make_feasible (the same numbers)
    ctl.make_feasible_many([x.cc for x in inputs])
    for i, x in enumerate(inputs):
        try:
            start.check_tip_shift(ctl, x, options)
        except InfeasibleTargetError as error:  # --max-tip-shift: this arm's, not the batch's
            outcomes[i] = error
            inputs[i] = None
    home = _home_bending(ctl, options.keyframe)
    arms = {}
    for i, x in enumerate(inputs):
        if x is None:
            continue
        try:
            arms[i] = start.prepare_arm(ctl, x, options, home)
        except InfeasibleTargetError as error:
            outcomes[i] = error
    if arms:
        live = list(arms)
        traces = _run(ctl, [inputs[i] for i in live], [arms[i] for i in live], options, nthread)
        for i, outcome in zip(live, traces, strict=True):
            outcomes[i] = outcome
    return outcomes


def _home_bending(ctl: CCController, keyframe: str | None) -> np.ndarray:
    """The bending state (K, 3) at the reset every arm starts from (``RunOptions.keyframe``),
    and its keyframe id (-1: ``mj_resetData``'s defaults)."""
    model, data = ctl.model, ctl.run_data()
    key = _keyframe(model, keyframe)
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)
    else:
        mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)
    return ctl.layout.bending_states(data)


def _keyframe(model: mujoco.MjModel, keyframe: str | None) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, keyframe) if keyframe else -1


def _batch(ctl: CCController, inputs: list, nthread: int | None) -> tuple:
    """A ``Batch`` of the controller's model, one simulation per arm, the jamming actuators
    disabled for the arms that do not jam; and which arms have them disabled."""
    model, n = ctl.model, len(inputs)
    threads = min(n, os.cpu_count() or 1) if nthread is None else nthread
    off = np.array([ctl.layout.has_jamming and not x.jams for x in inputs])
    with start.jamming_disabled(model, bool(off.all())):
        batch = mujoco.batch.Batch(model, n, threads)
    if off.any() and not off.all():  # a mixed batch: per simulation
        bits = batch.expand("opt.disableactuator")
        bits[off] |= 1 << JAMMING_GROUP
    return batch, off


def _run(ctl, inputs: list, arms: list, options: RunOptions, nthread) -> list[Outcome]:
    """The batch's physics: reset, static starts, settle, movement (module docstring)."""
    model, layout = ctl.model, ctl.layout
    n_arms, spc = len(arms), ctl.steps_per_control
    batch, jamming_off = _batch(ctl, inputs, nthread)
    batch.reset(keyframe=_keyframe(model, options.keyframe))
    read = Readout.of_batch(layout, batch)
    time_rows, warmstart = batch.bind("time"), batch.bind("qacc_warmstart")
    failed = np.zeros(n_arms, dtype=bool)
    outcomes: list = [None] * n_arms
    resting = [b for b, arm in enumerate(arms) if arm.rest is not None]
    for b in resting:
        qpos, pressures = arms[b].rest
        read.qpos[b], read.qvel[b] = qpos, 0.0
        read.act[b, layout.chamber_act.ravel()] = pressures.ravel()
        read.ctrl[b, layout.chamber_ctrl] = pressures.ravel()
    if resting:
        batch.forward(ids=np.array(resting))
    ctl.feedback.reset(n_arms=n_arms)
    if options.settle > 0:
        for b, x in enumerate(inputs):
            if x.tip_force is not None:
                read.ctrl[b, layout.tip_force_ctrl] = x.tip_force[0]
        holds = tuple(arm.hold for arm in arms)
        for n in range(start.settle_updates(ctl, options.settle)):
            ctl.feedback.update_batch(read, holds, n)
            batch.step(nstep=spc)
        unsettled = _Divergence(batch, read)(list(range(n_arms)))
        for b in unsettled:
            failed[b] = True
            outcomes[b] = SimulationUnstableError(start.SETTLE_UNSTABLE, None, 0)
        if unsettled:  # cleared: no longer stepped, and out of the movement's checks
            batch.reset(ids=np.array(unsettled), keyframe=_keyframe(model, options.keyframe))
        time_rows[:] = 0.0
        batch.forward()
        ctl.feedback.saturated[:] = 0  # the feedback state carries over; not the bookkeeping
    warmstart[:] = 0.0  # a replay starts the constraint solver cold: so does the record
    wall = time.perf_counter()
    moved = _move(ctl, batch, read, inputs, arms, failed, options)
    times, tips, n_done, failed_at, saturated = moved
    wall = time.perf_counter() - wall
    for b, (x, arm) in enumerate(zip(inputs, arms, strict=True)):
        if outcomes[b] is not None:
            continue
        if failed_at[b] >= 0:
            message = start.unstable_message(int(failed_at[b]), model)
            outcomes[b] = SimulationUnstableError(message, None, int(failed_at[b]))
            continue
        summary = start.summary(
            ctl,
            arm.ref,
            options,
            duration=x.duration,
            n_done=int(n_done[b]),
            saturated=int(saturated[b]),
            wall=wall,
            jamming_off=bool(jamming_off[b]),
        )
        outcomes[b] = ControlTrace(times[b], tips[b], {"n_steps": int(n_done[b]), **summary})
    return outcomes


def _move(ctl, batch, read: Readout, inputs: list, arms: list, failed, options: RunOptions):
    """The movement of every arm not ``failed``: per control instant the batched update, the
    tip loads, the time, then the physics stepped in C, the first step alone so that its
    forward pass (the state at the instant; RK4: ``mjSTAGE_POS`` of it) gives the tip.  An
    arm takes ``steps_per_control`` steps per instant, its last instant what is left of its
    steps.  Returns per arm its instants' times and tips, its steps done, the step it went
    unstable at (-1: none), and its saturated updates (``FeedbackLoop.saturated`` while it
    ran: the loop updates every arm of the batch at every instant, an arm that has ended
    too)."""
    model, layout = ctl.model, ctl.layout
    n_arms, spc = len(arms), ctl.steps_per_control
    n_steps = [x.n_steps for x in inputs]
    n_ctrl = [-(-steps // spc) for steps in n_steps]
    refs = tuple(arm.ref for arm in arms)
    loads = [(b, arm.load) for b, arm in enumerate(arms) if arm.load is not None]
    ending: dict = {}  # instant -> the arms whose last instant it is
    for b in range(n_arms):
        if not failed[b]:
            ending.setdefault(n_ctrl[b] - 1, []).append(b)
    time_rows, site_xpos, site_xmat = batch.bind("time"), read.site_xpos, read.site_xmat
    longest = max(n_ctrl)
    times = np.empty((n_arms, longest))
    # the frames copied whole at every instant (a plain copy; the record's sites picked after)
    xpos = np.empty((n_arms, longest, model.nsite, 3))
    xmat = np.empty((n_arms, longest, model.nsite, 9))
    rk4 = model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    failed_at = np.full(n_arms, -1)
    saturated = np.zeros(n_arms, dtype=np.int64)  # each arm's saturated updates while it ran
    instants = np.zeros(n_arms, dtype=np.int64)  # control instants each arm ran
    running = [b for b in range(n_arms) if not failed[b]]
    check = _Divergence(batch, read)
    bar = None
    if options.progress:
        from tqdm import tqdm

        bar = tqdm(
            total=sum(n_steps[b] for b in running), unit="step", desc="simulate", leave=False
        )
    for n in range(longest):
        if not running:
            break
        ids = None if len(running) == n_arms else np.array(running)
        ctl.feedback.update_batch(read, refs, n)
        for b, load in loads:
            read.ctrl[b, layout.tip_force_ctrl] = load[min(n, load.shape[0] - 1)]
        times[:, n] = time_rows
        last = ending.get(n, ())
        groups = [(ids, spc)]  # (simulations, steps): the common case, one group
        short = [b for b in last if n_steps[b] - spc * n < spc and b in running]
        if short:  # an arm's last, shorter period
            rest = [b for b in running if b not in short]
            groups = [(np.array(rest), spc)] if rest else []
            for b in short:
                groups.append((np.array([b]), n_steps[b] - spc * n))
        for group, chunk in groups:
            if rk4:
                batch.forward(ids=group, stage=mujoco.mjtStage.mjSTAGE_POS)
                _copy_frames(xpos, xmat, n, site_xpos, site_xmat, group)
                batch.step(ids=group, nstep=chunk)
            else:
                batch.step(ids=group, nstep=1)
                _copy_frames(xpos, xmat, n, site_xpos, site_xmat, group)
                if chunk > 1:
                    batch.step(ids=group, nstep=chunk - 1)
        diverged = check(running)
        ended = diverged + [b for b in last if b in running and b not in diverged]
        for b in diverged:
            failed_at[b] = spc * n + min(spc, n_steps[b] - spc * n) - 1
        if diverged:  # cleared: no longer stepped, and out of the next checks
            batch.reset(ids=np.array(diverged), keyframe=_keyframe(model, options.keyframe))
        for b in ended:
            running.remove(b)
            instants[b] = n + 1
            saturated[b] = ctl.feedback.saturated[b]
        if bar is not None:
            bar.update(sum(chunk * (n_arms if g is None else len(g)) for g, chunk in groups))
    if bar is not None:
        bar.close()
    sites = record_sites(layout)
    done = np.array([n_steps[b] if failed_at[b] < 0 else failed_at[b] + 1 for b in range(n_arms)])
    out_times = [times[b, : instants[b]].copy() for b in range(n_arms)]
    out_tips = [
        tips_in_base(xpos[b, : instants[b]][:, sites], xmat[b, : instants[b]][:, sites])
        for b in range(n_arms)
    ]
    return out_times, out_tips, done, failed_at, saturated


def _copy_frames(xpos, xmat, n: int, site_xpos, site_xmat, group) -> None:
    """The site frames of the arms ``group`` (None: all) into instant ``n`` of the record."""
    if group is None:
        xpos[:, n], xmat[:, n] = site_xpos, site_xmat
    else:
        xpos[group, n], xmat[group, n] = site_xpos[group], site_xmat[group]


class _Divergence:
    """Which running arms have diverged after a step: MuJoCo flagged (and reset) a non-finite
    state, or the chain diverged (``record.unstable``'s rule: a joint past pi, NaN included).
    The rule runs over every arm at once (one flag and one |qpos| reduction), and arm by arm
    only where it finds one; an arm that diverged is reset by the caller (its rows cleared,
    no longer stepped), so the others keep the cheap check."""

    def __init__(self, batch, read: Readout):
        first, end = min(_BAD_WARNINGS), max(_BAD_WARNINGS) + 1
        assert end - first == len(_BAD_WARNINGS), "the bad-state warnings are consecutive"
        self.flags = batch.warning[:, first:end, 1]  # a live view: MuJoCo's counters
        self.qpos = read.qpos

    def __call__(self, running: list) -> list:
        if not self.flags.any() and np.abs(self.qpos).max() <= np.pi:  # NaN fails it
            return []
        out = []
        for b in running:
            row = self.qpos[b]
            if self.flags[b].any() or not (row.max() <= np.pi and row.min() >= -np.pi):
                out.append(b)
        return out

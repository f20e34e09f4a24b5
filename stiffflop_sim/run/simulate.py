"""Headless controlled runs of the arm.

``run`` drives the physics of ``controller.model`` along a ``trajectory.Trajectory`` (knots
t (T,) s, module targets cc (T, K, 3); optionally a jamming schedule and a tip load) with a
``CCController`` and returns its ``record.RunRecord``, every physics step; ``trace`` runs the
same physics, to the bit, and keeps only the measured tip at the control instants
(``record.ControlTrace``: what a search needs), as a batch of one of ``batch.trace_batch``,
which runs many arms at once.  How long, from where and what else to keep are the
``RunOptions`` (``start``, with what every run does before its physics).  Trajectories and
their files are ``run.trajectory``'s, records ``run.record``'s.
"""

from __future__ import annotations

import time

import mujoco

from stiffflop_sim.control.controller import CCController
from stiffflop_sim.errors import SimulationUnstableError
from stiffflop_sim.run import start
from stiffflop_sim.run.record import ControlTrace, RecordedSteps, RunRecord, derive_record, unstable
from stiffflop_sim.run.start import RunOptions, jamming_disabled
from stiffflop_sim.run.stepping import step_recorded
from stiffflop_sim.run.trajectory import Trajectory

__all__ = [
    "RunOptions",
    "jamming_disabled",
    "run",
    "trace",
]


def run(
    controller: CCController, trajectory: Trajectory, options: RunOptions = RunOptions()
) -> RunRecord:
    """Run ``controller`` on its model along ``trajectory``: the ``RunRecord`` of every physics
    step (time, ctrl, state, tip and tip target, module states, schedule, load, contact).

    The arm starts from ``options.initial`` and, from home, the reference blends from that
    measured state into the trajectory over ``controller.gains.ramp_time`` (minimum jerk);
    ``tip_target`` records that blended reference.  ``trajectory.stiffness`` (T, K) is the
    jamming schedule and ``trajectory.tip_force`` (T, 3) N the external load at the tip in the
    base frame, both interpolated like cc (PCHIP), the load applied at the control instants;
    a settle holds their first knot (from home, unjammed: the jamming engages once the arm has
    settled at the first target, or, with no settle, once the ramp from home has reached it).
    Every check comes before anything runs: targets far outside the workspace
    (``trajectory.check_units``: likely a unit mistake), a load or schedule the model has no
    actuators for, ``options.max_tip_shift``, a record that would not fit in memory.

    Raises ``SimulationUnstableError`` (its ``record``: the steps up to the failure) when the
    physics diverges.  The controller is reset first; the ``Reference`` its ``prepare`` returns
    is not changed (where the run differs from it, a changed copy is used).
    """
    ctl = controller
    inputs = start.checked(ctl, trajectory, options)
    start.check_memory(ctl.model, ctl, inputs.n_steps, inputs.duration, True)
    unjammed = ctl.layout.has_jamming and not inputs.jams
    with start.jamming_disabled(ctl.model, unjammed):
        return _recorded_run(ctl, inputs, options, unjammed)


def trace(
    controller: CCController, trajectory: Trajectory, options: RunOptions = RunOptions()
) -> ControlTrace:
    """``run``'s physics, the same to the bit, stepped in C between control updates, keeping
    only the measured tip (M, 3) m at the control instants and the summary (``ControlTrace``;
    no per-step record, no contact): what a search needs, ~10 kB instead of ~4 MB.  A batch
    of one of ``batch.trace_batch``.  Raises ``SimulationUnstableError`` (no record) when the
    physics diverges, and ``InfeasibleTargetError`` where ``run`` does."""
    from stiffflop_sim.run.batch import trace_batch

    (outcome,) = trace_batch(controller, [trajectory], options, nthread=1)
    if isinstance(outcome, Exception):
        raise outcome
    return outcome


def _recorded_run(
    ctl: CCController, inputs: start.Inputs, options: RunOptions, jamming_off: bool
) -> RunRecord:
    """``run``'s run on the controller's MjData, ``jamming_off`` recorded in its summary."""
    model, layout = ctl.model, ctl.layout
    settle = options.settle
    ctl.reset()
    data = ctl.run_data()
    keyframe = options.keyframe
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, keyframe) if keyframe else -1
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)
    else:
        mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)
    arm = start.prepare_arm(ctl, inputs, options, layout.bending_states(data))
    if arm.rest is not None:
        start.write_rest(ctl, data, arm.rest)
    spc = ctl.steps_per_control
    if settle > 0:
        if inputs.tip_force is not None:
            data.ctrl[layout.tip_force_ctrl] = inputs.tip_force[0]
        for n in range(start.settle_updates(ctl, settle)):
            ctl.update(data, arm.hold, n)
            mujoco.mj_step(model, data, spc)
        if unstable(data, layout):
            raise SimulationUnstableError(start.SETTLE_UNSTABLE, None, 0)
        data.time = 0.0
        mujoco.mj_forward(model, data)
        # the feedback state carries over; only the bookkeeping restarts
        ctl.saturated_updates = 0
    # a replay starts the constraint solver cold: so does the record (bit-identical in contact)
    data.qacc_warmstart[:] = 0.0
    ref = arm.ref
    qpos0, qvel0, act0 = data.qpos.copy(), data.qvel.copy(), data.act.copy()
    bar = None
    if options.progress:
        from tqdm import tqdm

        bar = tqdm(total=inputs.n_steps, unit="step", desc="simulate", leave=False)
    wall = time.perf_counter()
    arrays, n_done, failed_at = step_recorded(model, data, ctl, ref, arm.load, inputs.n_steps, bar)
    wall = time.perf_counter() - wall
    if bar is not None:
        bar.close()
    extra = start.summary(
        ctl,
        ref,
        options,
        duration=inputs.duration,
        n_done=n_done,
        saturated=ctl.saturated_updates,
        wall=wall,
        jamming_off=jamming_off,
    )
    extra["stable"] = failed_at is None
    base_rot = data.site_xmat[layout.base_site].reshape(3, 3)  # the mount does not move
    frames = None if arrays["xpos"] is None else (arrays["xpos"][:n_done], arrays["xmat"][:n_done])
    steps = RecordedSteps(
        time=arrays["time"][:n_done],
        ctrl=arrays["ctrl"][:n_done],
        qpos=arrays["qpos"][:n_done],
        qpos0=qpos0,
        qvel0=qvel0,
        act0=act0,
        contact_force=arrays["contact"][:n_done] @ base_rot,
        frames=frames,
    )
    made = derive_record(model, layout, steps, ref, extra)
    if failed_at is not None:
        made.summary["unstable_at_step"] = int(failed_at)
        message = start.unstable_message(failed_at, model)
        raise SimulationUnstableError(message, made, failed_at)
    return made

"""What every controlled run does before its physics starts: its options, the checks of its
inputs, its references and static start, and the summary it ends with.  Shared by
``simulate.run`` (one ``MjData``, every physics step recorded) and ``batch.trace_batch`` (many
arms on one ``mujoco.batch.Batch``, the tip at the control instants), so that both run the same
arm from the same start to the bit.

- ``RunOptions``: how a run is run, checked when made;
- ``checked``: a trajectory's inputs, checked before anything is simulated (``Inputs``);
- ``prepare_arm``: its settle's hold, its static start and its movement's reference
  (``ArmStart``), all computed before the physics: none depends on the feedback state;
- ``jamming_disabled``: the jamming actuators off while a run that does not jam steps;
- ``summary``: what a run reports of itself.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import pathlib

import mujoco
import numpy as np
from scipy.interpolate import PchipInterpolator

from stiffflop_sim.choices import INITIAL_STATES
from stiffflop_sim.control.controller import CCController
from stiffflop_sim.control.reference import Reference
from stiffflop_sim.errors import InfeasibleTargetError, UserInputError, shown
from stiffflop_sim.kinematics import cc as kinematics
from stiffflop_sim.model.actuators import JAMMING_GROUP
from stiffflop_sim.run.record import model_names
from stiffflop_sim.run.trajectory import Trajectory, check_units, validate_tip_force

__all__ = [
    "ArmStart",
    "Inputs",
    "RunOptions",
    "check_tip_shift",
    "checked",
    "jamming_disabled",
    "prepare_arm",
    "rest_at_first_target",
    "settle_updates",
    "summary",
    "write_rest",
]


@dataclasses.dataclass(frozen=True, kw_only=True)
class RunOptions:
    """How a run is run, apart from the controller and the trajectory; checked when made (one
    ``UserInputError`` line per bad value), so a run refuses nothing of these after it starts.

    - ``duration`` s: how long the recorded run lasts (None: the trajectory's span, t[-1] -
      t[0]; a one-knot trajectory needs one: how long to hold it);
    - ``settle`` s: first bring the arm to the first target and hold it there this long,
      unrecorded; the record then starts (time 0, ``qpos0``) from that settled state;
    - ``initial``: where the arm starts (``choices.INITIAL_STATES``): ``"home"`` (the keyframe
      ``keyframe``: straight, at rest) or ``"static"`` (at rest at the first target, in the
      static equilibrium under its feed-forward pressures, so a settle starts without a
      transient from home);
    - ``max_tip_shift`` m: refuse a trajectory whose infeasible targets would have to move the
      commanded tip further than this (None or inf: any);
    - ``progress``: show a progress bar (tqdm) on stderr;
    - ``model_file``: the scene file the model was loaded from, which the record names by path
      and sha256 (``record.model_names``; None: unnamed);
    - ``keyframe``: the model's keyframe a ``"home"`` start resets to (None, or a name the model
      lacks: ``mj_resetData``'s defaults).

    The ``settle``, ``duration`` and ``initial`` that a ``Trajectory`` read from a file carries
    are not read by the run: a caller that wants them passes them here.
    """

    duration: float | None = None
    settle: float = 0.0
    initial: str = "home"
    max_tip_shift: float | None = None
    progress: bool = False
    model_file: str | pathlib.Path | None = None
    keyframe: str | None = "home"

    def __post_init__(self):
        if self.initial not in INITIAL_STATES:
            raise UserInputError(
                f"initial={self.initial!r}; allowed: {', '.join(map(repr, INITIAL_STATES))}"
            )
        if not (np.isfinite(self.settle) and self.settle >= 0):
            raise UserInputError(f"settle={self.settle} s must be finite and >= 0")
        duration = self.duration
        if duration is not None and not (np.isfinite(duration) and duration >= 0):
            raise UserInputError(f"duration={duration} s must be finite and >= 0")
        shift = self.max_tip_shift
        if shift is not None and not shift >= 0:  # NaN fails too
            raise UserInputError(f"max_tip_shift={shown(shift)} m; must be >= 0 (inf: any)")


@contextlib.contextmanager
def jamming_disabled(model: mujoco.MjModel, disable: bool):
    """While it lasts, ``model``'s jamming actuators (``JAMMING_GROUP``) are disabled
    (``opt.disableactuator``) if ``disable``; the option is restored afterwards.

    A run that never jams writes 0 to every jamming input, so those actuators apply exactly
    zero force, and adding a zero force leaves every other number as it was: the run is the
    same to the bit with them disabled (tested), the recorded ctrl still holds their zeros, and
    the record replays exactly on the model file as written.  Disabled, ``mj_step`` skips their
    force and is about 4 % faster on the shipped arm (docs/physics.md, "Unjammed steps").
    """
    before = int(model.opt.disableactuator)
    if disable:
        model.opt.disableactuator = before | (1 << JAMMING_GROUP)
    try:
        yield
    finally:
        model.opt.disableactuator = before


@dataclasses.dataclass(frozen=True)
class Inputs:
    """A run's inputs as ``checked`` passed them: knots ``t`` (T,) s, targets ``cc``
    (T, K, 3), the jamming schedule (T, K) and tip load (T, 3) N or None, the recorded
    ``duration`` s and its ``n_steps`` physics steps; ``jams``: whether the schedule jams."""

    t: np.ndarray
    cc: np.ndarray
    stiffness: np.ndarray | None
    tip_force: np.ndarray | None
    duration: float
    n_steps: int
    jams: bool


def checked(
    ctl: CCController, trajectory: Trajectory, options: RunOptions, *, tip_shift: bool = True
) -> Inputs:
    """Every check of a run's inputs, before any simulation: the duration leaves steps to
    simulate, targets far outside the workspace (``trajectory.check_units``: likely a unit
    mistake), a load or schedule the model has no actuators for (``UserInputError``), and,
    unless ``tip_shift`` is False (the caller checks it later: ``check_tip_shift``),
    ``options.max_tip_shift`` (``InfeasibleTargetError``)."""
    model, layout = ctl.model, ctl.layout
    t, cc = np.asarray(trajectory.t, float), np.asarray(trajectory.cc, float)
    stiffness, tip_force = trajectory.stiffness, trajectory.tip_force
    span = float(t[-1] - t[0]) if t.size > 1 else 0.0
    duration = span if options.duration is None else float(options.duration)
    n_steps = int(round(duration / model.opt.timestep))
    if n_steps == 0:
        raise UserInputError(
            f"duration={duration} s leaves nothing to simulate; a trajectory with one sample "
            "needs a duration (--duration), how long to hold it"
        )
    check_units(cc, layout.rest_length)
    if tip_force is not None:
        # the most this arm's chambers can push together (params.MAX_TIP_FORCE_SOURCE's rule
        # applied to the loaded model's weakest module)
        thrust = (ctl.map.chamber_area * ctl.map.max_pressure).sum(axis=-1).min()
        tip_force = validate_tip_force(tip_force, t.size, limit=float(thrust))
        if layout.tip_force_ctrl is None:
            raise UserInputError("this model has no tip_force_{x,y,z} actuators for a tip load")
    jams = stiffness is not None and bool(np.any(np.asarray(stiffness) > 0))
    if jams and not layout.has_jamming:
        raise UserInputError("this model has no jamming actuators for a stiffness schedule")
    inputs = Inputs(t, cc, stiffness, tip_force, duration, n_steps, jams)
    if tip_shift:
        check_tip_shift(ctl, inputs, options)
    return inputs


def check_tip_shift(ctl: CCController, inputs: Inputs, options: RunOptions) -> None:
    """Refuse (``InfeasibleTargetError``) a trajectory whose projection moves the commanded
    tip more than ``options.max_tip_shift`` m (None: any)."""
    if options.max_tip_shift is not None:
        _check_tip_shift(ctl, inputs.cc, options.max_tip_shift)


@dataclasses.dataclass(frozen=True)
class ArmStart:
    """What a run needs before its physics (``prepare_arm``): ``hold``, the settle's
    reference (None without a settle or a static start); ``rest``, the static start's
    (qpos (nq,), pressures (K, 3) Pa) or None; ``ref``, the movement's reference; ``load``,
    the tip load (M, 3) N at its control instants or None."""

    hold: Reference | None
    rest: tuple[np.ndarray, np.ndarray] | None
    ref: Reference
    load: np.ndarray | None


def prepare_arm(
    ctl: CCController, inputs: Inputs, options: RunOptions, home: np.ndarray
) -> ArmStart:
    """The references and the static start of a run whose arm is at ``home``, the bending
    state (K, 3) it starts from (the reset's).  From home the references blend from it into
    the trajectory over ``ctl.gains.ramp_time`` (minimum jerk): the settle's hold, or, with no
    settle, the movement's.  Raises ``InfeasibleTargetError`` for a first target the arm
    cannot rest at (a static start) and for what ``ctl.prepare`` refuses."""
    t, cc, stiffness = inputs.t, inputs.cc, inputs.stiffness
    settle, initial = options.settle, options.initial
    ctl.make_feasible(cc)  # once for the run: the first target's projection is part of it
    hold = _hold_reference(ctl, home, cc, settle, initial, stiffness)
    rest = first_rest(ctl, hold) if initial == "static" else None
    # from rest, blend into the first target; after settling, the arm is already there
    start = home if settle == 0 and initial == "home" else None
    ref = ctl.prepare(t, cc, inputs.duration, start=start, stiffness=stiffness)
    if start is not None:  # jamming engages once the ramp from home reached the first target
        ref = unjammed_before(ref, ctl.gains.ramp_time)
    load = None
    if inputs.tip_force is not None:
        load = _at_control_instants(t, inputs.tip_force, ref.times)
    return ArmStart(hold, rest, ref, load)


# what a run that diverged while settling says (no record: the settle is not recorded)
SETTLE_UNSTABLE = "simulation went unstable while settling"


def settle_updates(ctl: CCController, settle: float) -> int:
    """The control updates of a settle of ``settle`` s."""
    return int(round(settle / ctl.control_period))


def summary(
    ctl: CCController,
    ref: Reference,
    options: RunOptions,
    *,
    duration: float,
    n_done: int,
    saturated: int,
    wall: float,
    jamming_off: bool,
) -> dict:
    """What a run reports of itself (``RunRecord.summary``, ``ControlTrace.summary``):
    the targets its projection moved, its saturated updates, its speed over ``wall`` s, its
    timing, model, scene and start."""
    model, layout = ctl.model, ctl.layout
    return {
        "n_clipped_targets": int(ref.n_clipped),
        "projection_tip_shift_mm": 1e3 * ref.projection_tip_shift,
        "moved_targets": [
            {
                "sample": int(n),
                "modules": [int(i) for i in np.flatnonzero(ref.knot_moved[n])],
                "tip_shift_mm": 1e3 * float(ref.knot_tip_shift[n]),
            }
            for n in np.flatnonzero(ref.knot_moved.any(axis=-1))
        ],
        "saturated_control_updates": int(saturated),
        "wall_time_s": wall,
        "real_time_factor": (n_done * model.opt.timestep / wall) if wall > 0 else None,
        "steps_per_second": n_done / wall if wall > 0 else None,
        "timestep_s": float(model.opt.timestep),
        "control_period_s": float(ctl.control_period),
        "duration_s": duration,
        **model_names(options.model_file),  # found from any folder (``record.locate_model``)
        "stable": True,
        "scene": "tissue" if layout.contact_sensor is not None else "default",
        "initial": options.initial,
        "pneumatic_tau_s": float(model.actuator_dynprm[layout.actuators[0, 0], 0]),
        "jamming_k_max": layout.max_stiffness_ratio,
        "jamming_actuators_disabled": jamming_off,
    }


def unjammed_before(ref, ramp_time: float):
    """``ref`` with its jamming input zero at the control instants before ``ramp_time`` s: a
    copy (``dataclasses.replace``; the other arrays shared), as the controller's loop binds a
    reference by identity (``FeedbackLoop._bind``) and ``prepare``'s is not ours to change."""
    stiffness = ref.stiffness.copy()
    stiffness[ref.times < ramp_time] = 0.0
    return dataclasses.replace(ref, stiffness=stiffness)


# What a run keeps, in float64 values.  A record, per step: its time, ctrl, qpos, contact
# force, tip and tip target, measured and target cc, stiffness and load (``RunRecord``: 2.0 kB
# a step with 2 modules, measured), and the loop's own qpos, contact and ctrl held, from which
# the record is derived (so about twice the record while it is made).  A trace, per control
# instant: its time and the tip (``ControlTrace``).
def _run_bytes(model: mujoco.MjModel, ctl: CCController, n_steps: int, record: bool) -> float:
    if record:
        k = ctl.layout.n_modules
        per_step = 1 + 2 * model.nu + 2 * model.nq + 2 * 3 + 2 * 3 + 2 * 3 * k + k + 3
        return 8.0 * n_steps * per_step
    return 8.0 * -(-n_steps // ctl.steps_per_control) * (1 + 3)


def available_memory() -> float:
    """Bytes of memory available to a new allocation (Linux: MemAvailable; else physical)."""
    try:
        with open("/proc/meminfo") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return 1024.0 * float(line.split()[1])
    except OSError:
        pass
    return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))


def check_memory(model, ctl, n_steps: int, duration: float, record: bool) -> None:
    """Refuse a run whose arrays would take more than half the memory available now, before
    anything is allocated (``--duration 1e9`` asked for 1.46 TiB and died in numpy)."""
    needed, free = _run_bytes(model, ctl, n_steps, record), available_memory()
    if needed > 0.5 * free:
        raise UserInputError(
            f"duration={duration:g} s is {n_steps:,} steps of {1e3 * model.opt.timestep:g} ms; "
            f"its {'record' if record else 'trace'} would take {_gib(needed)}, more than half "
            f"the {_gib(free)} of memory available; simulate shorter pieces"
        )


def _gib(n_bytes: float) -> str:
    return f"{n_bytes / 2**30:.3g} GiB" if n_bytes < 2**40 else f"{n_bytes / 2**40:.3g} TiB"


def unstable_message(failed_at: int, model) -> str:
    return (
        f"simulation went unstable at step {failed_at} "
        f"(t = {failed_at * model.opt.timestep:.3f} s): non-finite or diverging state"
    )


def _check_tip_shift(ctl: CCController, cc: np.ndarray, limit: float) -> None:
    """Refuse a trajectory whose projection moves the commanded tip more than ``limit`` m."""
    feasible, _ = ctl.make_feasible(cc)
    shift = np.linalg.norm(kinematics.tip_pose(feasible)[0] - kinematics.tip_pose(cc)[0], axis=-1)
    worst = np.argsort(-shift)[:3]
    if shift[worst[0]] <= limit:
        return
    samples = "; ".join(
        f"sample {n}: cc = {np.round(cc[n], 4).tolist()}, tip moved {1e3 * shift[n]:.1f} mm"
        for n in worst
        if shift[n] > limit
    )
    raise InfeasibleTargetError(
        f"reaching the workspace would move the tip by up to {1e3 * shift[worst[0]]:.1f} mm, "
        f"more than the {1e3 * limit:g} mm allowed (--max-tip-shift): {samples}"
    )


def _hold_reference(ctl: CCController, home, cc, settle: float, initial: str, stiffness):
    """The reference that holds the first target for the settle (from home: ramped in over at
    most half the settle time, and unjammed; the jamming engages once settled there), whose
    first instant the static start reads too (``first_rest``; one prepared
    reference instead of two); None when neither is asked for."""
    if settle == 0 and initial != "static":
        return None
    ramped = initial == "home"
    hold = ctl.prepare(
        np.zeros(1),
        cc[:1],
        settle,
        start=home if ramped else None,
        ramp_time=min(ctl.gains.ramp_time, 0.5 * settle),
        stiffness=None if stiffness is None else np.asarray(stiffness, float)[:1],
    )
    if ramped:  # jam once settled at the first target, not straight at home (a new Reference)
        hold = dataclasses.replace(hold, stiffness=np.zeros_like(hold.stiffness))
    return hold


def first_rest(ctl: CCController, hold) -> tuple[np.ndarray, np.ndarray]:
    """The static equilibrium of the first target (the first instant of ``hold``, the
    reference that holds it) under its feed-forward pressures: (qpos (nq,), pressures (K, 3)
    Pa), what ``rest_at_first_target`` writes.  Contact is not part of the solve: a first
    target inside the tissue starts the arm inside it."""
    pressures = hold.p_ff[0]
    try:
        qpos = ctl.statics.equilibrium(hold.cc[0], pressures)
    except RuntimeError as error:  # a first target the arm cannot rest at, open loop
        raise InfeasibleTargetError(
            f"{error}: the arm cannot rest there under its feed-forward pressures; start from "
            "home (--initial home)"
        ) from error
    return qpos, pressures


def rest_at_first_target(ctl: CCController, data: mujoco.MjData, hold) -> None:
    """Put ``data`` at rest at the first target of ``hold`` (``first_rest``, ``write_rest``)."""
    write_rest(ctl, data, first_rest(ctl, hold))


def write_rest(ctl: CCController, data: mujoco.MjData, rest: tuple) -> None:
    """Put ``data`` at ``rest`` (``first_rest``'s): the pose, zero velocity, the feed-forward
    pressures as valve command and chamber pressure alike; then ``mj_forward``."""
    qpos, pressures = rest
    data.qpos[:] = qpos
    data.qvel[:] = 0.0
    data.act[ctl.layout.chamber_act.ravel()] = pressures.ravel()
    data.ctrl[ctl.layout.chamber_ctrl] = pressures.ravel()
    mujoco.mj_forward(ctl.model, data)


def _at_control_instants(t, values: np.ndarray, instants: np.ndarray) -> np.ndarray:
    """``values`` (T, ...) at knots ``t`` interpolated like cc (PCHIP) at ``instants`` (M,) s
    from the first knot, held at the ends."""
    t = np.asarray(t, dtype=float)
    if t.size == 1:
        return np.repeat(values[:1], instants.size, axis=0)
    span = np.clip(instants, 0.0, t[-1] - t[0])
    return PchipInterpolator(t - t[0], values, axis=0)(span)

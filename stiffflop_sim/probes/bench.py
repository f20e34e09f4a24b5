"""Throughput benchmark of the controlled rollout loop against bare ``mj_step``.

The machine is shared and noisy, so every figure is a ratio to a baseline
measured in the same process, interleaved with the measurement:

- ``bare_python``: a Python loop calling ``mujoco.mj_step(model, data)`` once per
  step (what any Python controller pays at minimum);
- ``bare_c``: ``mujoco.mj_step(model, data, nstep)``, the C loop, no Python per step;
- ``controlled``: ``run.run`` on the dynamic sweep demo, which runs
  the controller at its own rate and records ctrl and qpos at every physics step
  (the derived record is computed after the loop and timed separately);
- ``replay_c``: the controlled run's own steps again, its recorded ctrl from its recorded
  initial state, in C (``mujoco.rollout``), which reproduces the record's qpos to the bit
  (``replay_matches_record``).  This is what the run's physics costs: the baselines above
  step a straight arm at rest, and a moving, bending arm costs more per step (measured
  1.07-1.11x), which is physics, not overhead.  Both ratios are reported.
"""

from __future__ import annotations

import statistics
import time

import mujoco
import numpy as np
from mujoco import rollout

from stiffflop_sim.control.controller import CCController
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.physics.layout import ArmLayout
from stiffflop_sim.run import Trajectory, demo_trajectory, run

__all__ = ["bare_c", "bare_start", "replay_c", "run_benchmark"]


def bare_start(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """The baseline's state: home keyframe, every chamber at half its pressure range, every
    other input (jamming, tip load) at 0.  (Every ctrl at half its range, as this benchmark
    once did, drives the jamming and the tip load too, and the arm goes unstable within 0.1 s;
    MuJoCo then resets it, and the baseline timed resets.)"""
    layout = ArmLayout(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    data.ctrl[:] = 0.0
    data.ctrl[layout.chamber_ctrl] = 0.5 * model.actuator_ctrlrange[layout.chamber_ctrl, 1]


def _bare_python(model, data, n_steps: int) -> float:
    bare_start(model, data)
    start = time.perf_counter()
    for _ in range(n_steps):
        mujoco.mj_step(model, data)
    return n_steps / (time.perf_counter() - start)


def bare_c(model, data, n_steps: int) -> float:
    """Steps/s of ``mj_step(model, data, n_steps)`` from ``bare_start``."""
    bare_start(model, data)
    start = time.perf_counter()
    mujoco.mj_step(model, data, nstep=n_steps)
    return n_steps / (time.perf_counter() - start)


def replay_c(model: mujoco.MjModel, record, data: mujoco.MjData) -> tuple[float, bool]:
    """(steps/s, bitwise equal) of ``record``'s own steps replayed in C: its ctrl from its
    qpos0, qvel0 and act0 through ``mujoco.rollout``, and whether the replay's state before
    each step equals the record's qpos."""
    mujoco.mj_resetData(model, data)
    data.qpos[:], data.qvel[:], data.act[:] = record.qpos0, record.qvel0, record.act0
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    control = np.ascontiguousarray(record.ctrl[None])
    start = time.perf_counter()
    states, _ = rollout.rollout(model, data, state, control)
    seconds = time.perf_counter() - start
    qpos = states[0, :-1, 1 : 1 + model.nq]  # after step k = before step k + 1 (after time)
    return len(record.ctrl) / seconds, bool(np.array_equal(qpos, record.qpos[1:]))


def run_benchmark(
    model: mujoco.MjModel,
    *,
    seconds: float = 3.0,
    repeats: int = 3,
    controller: CCController | None = None,
) -> dict:
    """Interleave baseline and controlled runs ``repeats`` times; report medians and ratios."""
    if not seconds > 0 or repeats < 1:
        raise UserInputError(f"seconds={seconds} must be > 0 and repeats={repeats} >= 1")
    data = mujoco.MjData(model)
    ctl = controller or CCController(model)
    t, cc = demo_trajectory("sweep", n_modules=ctl.layout.n_modules)
    t = t * (seconds / t[-1])
    n_steps = int(round(seconds / model.opt.timestep))
    rates = {
        "bare_python": [],
        "bare_c": [],
        "replay_c": [],
        "controlled_loop": [],
        "controlled_total": [],
    }
    matches = []
    for _ in range(repeats):
        rates["bare_python"].append(_bare_python(model, data, n_steps))
        rates["bare_c"].append(bare_c(model, data, n_steps))
        start = time.perf_counter()
        record = run(ctl, Trajectory(t, cc))
        total = time.perf_counter() - start
        rates["controlled_loop"].append(record.summary["steps_per_second"])
        rates["controlled_total"].append(record.summary["n_steps"] / total)
        rate, match = replay_c(model, record, data)
        rates["replay_c"].append(rate)
        matches.append(match)
    med = {key: statistics.median(values) for key, values in rates.items()}
    return {
        "model_nv": int(model.nv),
        "timestep_s": float(model.opt.timestep),
        "steps_per_run": n_steps,
        "repeats": repeats,
        "steps_per_second": med,
        "samples": rates,
        "ratio_controlled_loop_to_bare_python": med["controlled_loop"] / med["bare_python"],
        "ratio_controlled_loop_to_bare_c": med["controlled_loop"] / med["bare_c"],
        "ratio_controlled_total_to_bare_c": med["controlled_total"] / med["bare_c"],
        "ratio_controlled_loop_to_replay_c": med["controlled_loop"] / med["replay_c"],
        "ratio_controlled_total_to_replay_c": med["controlled_total"] / med["replay_c"],
        "replay_cost_over_bare_c": med["bare_c"] / med["replay_c"],
        "replay_matches_record": all(matches),
        "real_time_factor_controlled_loop": med["controlled_loop"] * model.opt.timestep,
        "real_time_factor_bare_c": med["bare_c"] * model.opt.timestep,
        "tip_error_rms_mm_last_run": record.summary["tip_error_mm"]["rms"],
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
    }

"""Throughput benchmark of the controlled rollout loop against bare ``mj_step``.

The machine is shared and noisy, so every figure is a ratio to a baseline
measured in the same process, interleaved with the measurement:

- ``bare_python``: a Python loop calling ``mujoco.mj_step(model, data)`` once per
  step (what any Python controller pays at minimum);
- ``bare_c``: ``mujoco.mj_step(model, data, nstep)``, the C loop, no Python per step;
- ``controlled``: ``simulate.run_trajectory`` on the dynamic sweep demo, which runs
  the controller at its own rate and records ctrl and qpos at every physics step
  (the derived record is computed after the loop and timed separately).
"""

from __future__ import annotations

import statistics
import time

import mujoco
import numpy as np

from . import simulate
from .controller import CCController
from .errors import UserInputError
from .robot import ArmLayout

__all__ = ["bare_c", "bare_start", "run_benchmark"]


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


def run_benchmark(model: mujoco.MjModel, *, seconds: float = 3.0, repeats: int = 3) -> dict:
    """Interleave baseline and controlled runs ``repeats`` times; report medians and ratios."""
    if not seconds > 0 or repeats < 1:
        raise UserInputError(f"seconds={seconds} must be > 0 and repeats={repeats} >= 1")
    data = mujoco.MjData(model)
    ctl = CCController(model)
    t, cc = simulate.demo_trajectory("sweep", n_modules=ctl.layout.n_modules)
    t = t * (seconds / t[-1])
    n_steps = int(round(seconds / model.opt.timestep))
    rates = {"bare_python": [], "bare_c": [], "controlled_loop": [], "controlled_total": []}
    for _ in range(repeats):
        rates["bare_python"].append(_bare_python(model, data, n_steps))
        rates["bare_c"].append(bare_c(model, data, n_steps))
        start = time.perf_counter()
        record = simulate.run_trajectory(model, t, cc, controller=ctl)
        total = time.perf_counter() - start
        rates["controlled_loop"].append(record.summary["steps_per_second"])
        rates["controlled_total"].append(record.summary["n_steps"] / total)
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
        "real_time_factor_controlled_loop": med["controlled_loop"] * model.opt.timestep,
        "real_time_factor_bare_c": med["bare_c"] * model.opt.timestep,
        "tip_error_rms_mm_last_run": record.summary["tip_error_mm"]["rms"],
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
    }

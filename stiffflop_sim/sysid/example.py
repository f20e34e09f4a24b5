"""Example measurements (``stiffflop identify --make-example DIR``): a known arm, measured.

The "measured" arm is the default arm (or ``base``) perturbed as a real one might differ
(``EXAMPLE_TRUTH``: the silicone 20 % stiffer, a 50 ms pneumatic lag, an 8 ms dead time, a
jammed core 2x stiffer rather than 3x).  Two experiments, sampled at 100 Hz:

- ``steps.csv``: pressure steps and holds on single chambers, then on a whole module, then
  release (the arm unjammed);
- ``jammed.csv``: inflate, jam both modules (v = 1), change the pressures and add a tip load
  while jammed.

The tip is the open-loop rollout's (``rollout.predicted_tip``) plus Gaussian noise of 0.05 mm
per axis, seeded: the same files every time.  ``truth.toml`` beside them is the perturbed arm,
so the identification can be checked against it.
"""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np

from stiffflop_sim.params import RobotParams
from stiffflop_sim.robot_file import write_robot_file
from stiffflop_sim.sysid.data import Experiment, write_experiment
from stiffflop_sim.sysid.rollout import predicted_tip

__all__ = [
    "EXAMPLE_FILES",
    "EXAMPLE_TRUTH",
    "NOISE",
    "example_inputs",
    "make_example",
    "measured",
]

NOISE = 0.05e-3  # m, standard deviation per axis of the example's tip measurement
SAMPLE_RATE = 100.0  # Hz
EXAMPLE_FILES = ("steps.csv", "jammed.csv", "truth.toml")


def EXAMPLE_TRUTH(base: RobotParams) -> RobotParams:  # noqa: N802 - a constant of the base arm
    """The perturbed arm the example measures."""
    return base.replace(
        material__youngs_modulus=1.2 * base.material.youngs_modulus,
        pneumatic__tau=0.05,
        pneumatic__delay=0.008,
        jamming__k_max=2.0,
    )


def _schedule(events: list, duration: float, columns: int):
    """(t, values (T, columns)): values held piecewise constant from each event (time,
    {column: value}) on."""
    t = np.arange(int(round(duration * SAMPLE_RATE)) + 1) / SAMPLE_RATE
    values = np.zeros((t.size, columns))
    for start, changes in events:
        for column, value in changes.items():
            values[t >= start - 1e-9, column] = value
    return t, values


def example_inputs(params: RobotParams, duration: float = 1.2, jammed: bool = True):
    """The example's experiments for the arm ``params`` (tips zero, to be measured): pressure
    steps on single chambers and a module, and, with ``jammed``, a jammed hold that changes
    pressures and adds a tip load.  ``duration`` (s) scales every event's time."""
    k, p = params.n_modules, params.module.max_pressure
    s = duration / 1.2
    last = k - 1

    def chamber(i, c):
        return 3 * i + c

    steps = [
        (0.10 * s, {chamber(0, 0): 0.3 * p}),
        (0.40 * s, {chamber(last, 1): 0.4 * p}),
        (0.70 * s, {chamber(0, 1): 0.2 * p, chamber(0, 2): 0.2 * p}),
        (0.95 * s, {c: 0.0 for c in range(3 * k)}),
    ]
    t, values = _schedule(steps, duration, 3 * k)
    out = [
        Experiment("steps", t, values.reshape(-1, k, 3), np.zeros((t.size, 3))),
    ]
    if jammed:
        events = [
            (0.10 * s, {chamber(0, 0): 0.3 * p, chamber(last, 0): 0.3 * p}),
            (0.35 * s, {3 * k + i: 1.0 for i in range(k)}),
            (0.45 * s, {chamber(0, 0): 0.6 * p, chamber(last, 2): 0.3 * p}),
        ]
        t, values = _schedule(events, duration, 4 * k)
        force = np.zeros((t.size, 3))
        force[t >= 0.75 * s - 1e-9, 0] = 0.1  # N along base x, while jammed
        out.append(
            Experiment(
                "jammed",
                t,
                values[:, : 3 * k].reshape(-1, k, 3),
                np.zeros((t.size, 3)),
                stiffening=values[:, 3 * k :],
                tip_force=force,
            )
        )
    return out


def measured(truth: RobotParams, experiments, noise: float = NOISE, seed: int = 0):
    """``experiments`` with the tip ``truth``'s arm reaches, plus Gaussian noise (m), seeded."""
    rng = np.random.default_rng(seed)
    out = []
    for exp in experiments:
        tip = predicted_tip(truth, exp)
        out.append(dataclasses.replace(exp, tip=tip + rng.normal(0.0, noise, tip.shape)))
    return out


def make_example(folder: str | pathlib.Path, base: RobotParams, seed: int = 0) -> list[str]:
    """Write the example measurements of ``EXAMPLE_TRUTH(base)`` into ``folder`` (checked by
    the caller); returns the names written."""
    folder = pathlib.Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    truth = EXAMPLE_TRUTH(base)
    for exp in measured(truth, example_inputs(truth), seed=seed):
        write_experiment(folder / f"{exp.name}.csv", exp)
    write_robot_file(
        truth,
        folder / "truth.toml",
        header="The arm that stiffflop identify --make-example measured (not read by identify).",
    )
    return list(EXAMPLE_FILES)

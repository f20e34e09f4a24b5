"""Stiffness from the variability of several demonstrations, played on the physics.

The paper's idea, as it means it: where the demonstrations of a movement agree, the robot
should be stiff; where they vary, compliant.  One recording cannot say where that is
(``variability``: its GMR covariance is the model's spread), so here ``COUNT`` realisations of
the octopus reach (``stiffflop_learning.realisations``: each shifted in time by up to
``TIMING`` of the movement and tracked with ``NOISE_STD`` of noise) are pre-processed and
retargeted to the robot's modules like the demonstration, and the variance of each module's
end point over them (``stiffness.module_tip_spread``) is mapped to a jamming schedule:

- ``spread, relative``: stiffness proportional to precision against the most certain instant
  (``stiffness.schedule_from_variance``, the one-demonstration study's rule);
- ``spread, tolerance``: against ``TOLERANCE`` in metres (``stiffness.schedule_from_spread``):
  stiff wherever the demonstrations agree within TOLERANCE / sqrt(k_max);

next to always soft (v = 0), always stiff (v = 1), and a hand-made schedule that is not a rule
(module 1 jammed over the first ``HAND_MADE_UNTIL`` of the movement, where it moves
slowly), which shows what a schedule can gain on this arm.  Each is played with the
imitation's module targets under the ``variability`` study's disturbances
(``variability.play_schedules``); the figure they are compared by is the mean over the
disturbances of the tip error RMS in their windows (``variability.mean_window_error``).

Writes ``report.json`` into ``--out``; the console prints one line per schedule.  25
rollouts, about 30 s: ``stiffflop variability-demos --out DIR`` (or ``python -m`` this module).
"""

from __future__ import annotations

import pathlib

import numpy as np

from stiffflop_learning import pipeline, surfaces
from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.studies import variability
from stiffflop_learning.realisations import reach_realisations
from stiffflop_learning.stiffness import (
    module_ends,
    module_tip_spread,
    schedule_from_spread,
    schedule_from_variance,
)
from stiffflop_sim.atomic import atomic_write_json
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.output import out_folder

__all__ = ["demonstration_spread", "main", "measure"]

COUNT = 8  # demonstrations: enough for a variance per instant (7 degrees of freedom)
TIMING = 0.04  # of the movement: +-80 ms of 2 s, an onset that varies by a few frames
NOISE_STD = 5e-4  # m, tracking noise on the 0.2 m raw arm (the noisy-recording tests' figure)
TOLERANCE = 5e-4  # m: the 0.5 mm of a reward of 0.95 at delta = 100 /m
SPREAD_FLOOR = 1e-12  # m^2, (1 um)^2: keeps a spread > 0 where every demonstration agrees
HAND_MADE_UNTIL = 0.3  # normalised: module 1's end moves <= 8 mm/s to t = 0.2, 29 mm/s at 0.3
SEED = 0


def demonstration_spread(config: ExperimentConfig, robot, *, count, timing, noise_std, seed):
    """(spread (n_t, K) m^2, module variables (count, n_t, K, 3)) of the realisations, each
    pre-processed and retargeted as the experiment's demonstration is."""
    recordings = reach_realisations(count, timing=timing, noise_std=noise_std, seed=seed)
    cc = []
    for raw in recordings:
        angles, offsets = surfaces.to_surfaces(pipeline.scale_recording(raw, config.robot_length))
        cc.append(pipeline.retarget_to_robot(angles, offsets, robot))
    cc = np.array(cc)
    return np.maximum(module_tip_spread(cc), SPREAD_FLOOR), cc


def measure(
    out_dir,
    *,
    count=COUNT,
    timing=TIMING,
    noise_std=NOISE_STD,
    tolerance=TOLERANCE,
    seed=SEED,
    load_n=variability.FORCE,
    overwrite=False,
) -> dict:
    """Play the schedules (module docstring); writes and returns out_dir/report.json."""
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise UserInputError(f"--tolerance {tolerance!r} m; must be finite and > 0")
    out_dir = pathlib.Path(out_dir)
    out_folder(out_dir, ["report.json"], overwrite)
    config = ExperimentConfig()
    demo = task.demonstration(config)
    robot = demo.decoder.robot
    try:
        spread, _ = demonstration_spread(
            config, robot, count=count, timing=timing, noise_std=noise_std, seed=seed
        )
    except ValueError as error:  # a count, timing or noise the realisations refuse
        raise UserInputError(str(error)) from error
    k_max = task.arm_params(config).jamming.k_max
    hand = np.zeros_like(spread)
    hand[demo.t <= HAND_MADE_UNTIL, 0] = 1.0
    plans = {
        "spread, relative": schedule_from_variance(spread, k_max),
        f"spread, tolerance {1e3 * tolerance:g} mm": schedule_from_spread(spread, k_max, tolerance),
        "soft": np.zeros_like(spread),
        "stiff": np.ones_like(spread),
        f"hand-made: module 1 jammed for t <= {HAND_MADE_UNTIL}": hand,
    }
    cc = demo.decoder.cc(demo.policy)
    results = variability.play_schedules(config, demo, cc, plans, load_n)
    # how fast each module's end moves along the played targets: what a jammed module resists
    ends = module_ends(cc)
    speed = np.linalg.norm(np.gradient(ends, config.motion_duration * demo.t, axis=0), axis=-1)
    report = {
        "demonstrations": {
            "count": count,
            "timing": timing,
            "noise_std_m": noise_std,
            "seed": seed,
            "spread_mm": (1e3 * np.sqrt(spread)).tolist(),
        },
        "target_end_speed_mm_s": (1e3 * speed).tolist(),
        "tolerance_m": tolerance,
        "k_max": k_max,
        "force_n": load_n,
        "windows_s": variability.disturbance_windows(config.motion_duration),
        "t": demo.t.tolist(),
        "schedules": {name: v.tolist() for name, v in plans.items()},
        "mean_window_error_mm": {
            name: variability.mean_window_error(row) for name, row in results.items()
        },
        "results": results,
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out_dir / "report.json", report)
    return report


def summary_lines(report: dict) -> list[str]:
    labels = list(report["windows_s"])
    lines = [
        "tip error RMS (mm) in each disturbance's window under its load; mean over them; "
        "whole movement undisturbed; mean v per module"
    ]
    for name, row in report["results"].items():
        cells = ", ".join(f"{label} {row[label]['window_rms_mm']:.2f}" for label in labels)
        v = np.mean(report["schedules"][name], axis=0)
        lines.append(
            f"{name}: {cells}; mean {report['mean_window_error_mm'][name]:.2f}; undisturbed "
            f"{row['undisturbed']['rms_mm']:.2f}; v {', '.join(f'{x:.2f}' for x in v)}"
        )
    return lines


def add_arguments(parser):
    parser.add_argument("--out", type=pathlib.Path, required=True, help="output folder")
    parser.add_argument("--count", type=int, default=COUNT, help="demonstrations")
    parser.add_argument("--timing", type=float, default=TIMING, help="largest time shift")
    parser.add_argument("--noise-std", type=float, default=NOISE_STD, help="tracking noise, m")
    parser.add_argument("--tolerance", type=float, default=TOLERANCE, help="m")
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--force", action="store_true", help="replace an existing report.json")
    return parser


def main(args) -> int:
    report = measure(
        args.out,
        count=args.count,
        timing=args.timing,
        noise_std=args.noise_std,
        tolerance=args.tolerance,
        seed=args.seed,
        overwrite=args.force,
    )
    for line in summary_lines(report):
        print(line)
    return 0


if __name__ == "__main__":  # python -m stiffflop_learning.experiment.studies.variability_demos
    from stiffflop_learning.experiment.studies.new_goals import run_as_script

    run_as_script(add_arguments, main, __doc__)

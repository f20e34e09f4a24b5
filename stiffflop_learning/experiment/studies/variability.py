"""Stiffness from the demonstration's variability, played on the physics under a tip load.

The schedule v(t) per module comes from the GMR covariance of the demonstration's DS-GMR model
(``stiffflop_learning.stiffness``: stiffness proportional to precision, within the jamming's
1..k_max). It is played with the motion (the imitation, or the best policy of a finished ``stiffflop
reproduce`` folder), by ``stiffflop_sim.run.run`` (a ``Trajectory`` with ``stiffness=v``,
``tip_force=F``) with the experiment's settings (start at rest at the first target, 0.3 s settle,
2 s movement), next to the constant schedules v = 0 (soft) and v = 1 (stiff, jammed for the
whole movement).

Disturbances (``DISTURBANCES``): a lateral tip force along the base x axis of ``FORCE`` =
0.05 N, the top of the range where the arm's compliance is linear within 2 % (bent poses,
gravity on; ``docs/physics.md`` section 1), as 0.2 s pulses centred at 0.5, 1.0 and 1.5 s of
the movement and as a step from 1.0 s to its end.  The load is given on the trajectory's
knots (40 ms apart) and interpolated like them (PCHIP), so a pulse rises and falls within one
knot interval.

Measured, per schedule and disturbance, on the movement's record (time 0 to 2 s): the tip
error |tip - tip_target| (the target tip by CC kinematics of the commanded modules), RMS and
max over the movement and over each disturbance's window (``disturbance_windows``: its start
to 0.3 s after its end, the step's to the movement's end).  Every schedule is measured in the
same windows, undisturbed too (``undisturbed.windows``), so that a window's error under its
load is read against the same window without it (``tip_error_rows``); ``deflection``: |tip -
tip of the same schedule without the load|, max; and, undisturbed, the tip distances to the
octopus goal at t = 0.2, 0.5, 1 and the fraction of steps with a chamber command at its bound
(a jammed module that must move saturates them).  The console summary (``summary_lines``)
prints those window RMS values, undisturbed -> disturbed, from report.json.
"""

from __future__ import annotations

import pathlib

import numpy as np

from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig, read_config
from stiffflop_learning.experiment.rollouts.evaluators import PhysicsEvaluator
from stiffflop_learning.policy import gmm_from_policy
from stiffflop_learning.stiffness import module_variance, schedule_from_variance
from stiffflop_sim.atomic import atomic_write_json
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.output import out_folder

__all__ = [
    "DISTURBANCES",
    "FORCE",
    "add_arguments",
    "disturbance_windows",
    "main",
    "mean_window_error",
    "measure_variability",
    "play_schedules",
    "schedules",
    "summary_lines",
    "tip_error_rows",
    "tip_load",
]

FORCE = 0.05  # N, the linear range's top (module docstring)
WINDOW_AFTER = 0.3  # s, how long after a disturbance its window lasts
# name -> (start, end) s within the 2 s movement: 0.2 s pulses and a step to the end
DISTURBANCES = {
    "pulse at 0.5 s": (0.4, 0.6),
    "pulse at 1.0 s": (0.9, 1.1),
    "pulse at 1.5 s": (1.4, 1.6),
    "step from 1.0 s": (1.0, None),
}


def schedules(demo, n_modules: int, k_max: float) -> dict[str, np.ndarray]:
    """The three schedules (n_t, K) on the demonstration's t grid, and the variance behind v."""
    gmm = gmm_from_policy(demo.policy, demo.decoder.template)
    variance = module_variance(gmm, demo.t, demo.decoder.s, n_modules)
    v = schedule_from_variance(variance, k_max)
    return {"variability": v, "soft": np.zeros_like(v), "stiff": np.ones_like(v)}, variance


def tip_load(times: np.ndarray, start: float, end: float | None, load_n: float) -> np.ndarray:
    """(T, 3) N on the knots ``times``: ``load_n`` N along x from ``start`` to ``end`` (None:
    on)."""
    on = (times >= start) & (times <= (np.inf if end is None else end))
    load = np.zeros((times.size, 3))
    load[on, 0] = load_n
    return load


def disturbance_windows(motion_duration: float) -> dict[str, list[float]]:
    """Each disturbance's window [start, stop] s in a ``motion_duration`` s movement: from its
    start to ``WINDOW_AFTER`` after its end (the step's: to the movement's end)."""
    windows = {}
    for label, (start, end) in DISTURBANCES.items():
        stop = motion_duration if end is None else min(end + WINDOW_AFTER, motion_duration)
        windows[label] = [round(start, 9), round(stop, 9)]
    return windows


def _rms_max(record, window) -> tuple[float, float]:
    """RMS and max (mm) of |tip - tip_target| over the steps of ``record`` in ``window`` s."""
    error = np.linalg.norm(record.tip - record.tip_target, axis=-1)
    inside = (record.time >= window[0]) & (record.time <= window[1])
    return float(1e3 * np.sqrt(np.mean(error[inside] ** 2))), float(1e3 * error[inside].max())


def tip_error_rows(calm, pushed: dict, motion_duration: float) -> dict:
    """One schedule's tip errors: "undisturbed" (the record ``calm``) and one entry per
    disturbance (``pushed``: label -> its record).

    undisturbed: ``rms_mm``, ``max_mm`` over the movement (0 to ``motion_duration`` s) and
    ``windows``: per disturbance, its ``window_s`` (``disturbance_windows``) and the RMS and
    max there.  A disturbance: the same over the movement, ``window_s``, ``window_rms_mm`` and
    ``window_max_mm`` in that window, ``undisturbed_window_rms_mm`` (the same window of
    ``calm``) and ``deflection_max_mm`` (max |tip - calm tip|).
    """
    windows = disturbance_windows(motion_duration)
    movement = (0.0, motion_duration)
    rms, peak = _rms_max(calm, movement)
    calm_windows = {}
    for label, window in windows.items():
        w_rms, w_max = _rms_max(calm, window)
        calm_windows[label] = {"window_s": window, "rms_mm": w_rms, "max_mm": w_max}
    row = {"undisturbed": {"rms_mm": rms, "max_mm": peak, "windows": calm_windows}}
    for label, record in pushed.items():
        rms, peak = _rms_max(record, movement)
        w_rms, w_max = _rms_max(record, windows[label])
        n = min(len(record.tip), len(calm.tip))
        row[label] = {
            "rms_mm": rms,
            "max_mm": peak,
            "window_s": windows[label],
            "window_rms_mm": w_rms,
            "window_max_mm": w_max,
            "undisturbed_window_rms_mm": calm_windows[label]["rms_mm"],
            "deflection_max_mm": float(
                1e3 * np.linalg.norm(record.tip[:n] - calm.tip[:n], axis=-1).max()
            ),
        }
    return row


def summary_lines(report: dict) -> list[str]:
    """The console summary of a report.json: the windows, then per schedule the tip error RMS
    in each disturbance's window, undisturbed -> disturbed (the same window for every
    schedule), and over the whole movement undisturbed."""
    windows = report["windows_s"]
    spans = ", ".join(f"{label} [{a:g}, {b:g}]" for label, (a, b) in windows.items())
    lines = [
        "tip error RMS (mm) in each disturbance's window, undisturbed -> disturbed; the same"
        " windows for every schedule",
        f"windows (s): {spans}",
    ]
    for name, row in report["results"].items():
        calm = row["undisturbed"]
        cells = [
            f"{label} {calm['windows'][label]['rms_mm']:.2f} -> {row[label]['window_rms_mm']:.2f}"
            for label in windows
        ]
        lines.append(
            f"{name}: " + ", ".join(cells) + f"; whole movement, undisturbed {calm['rms_mm']:.2f}"
        )
    return lines


def measure_variability(
    out_dir, *, source=None, load_n: float = FORCE, overwrite: bool = False, model=None
) -> dict:
    """Play the three schedules under every disturbance, a tip load of ``load_n`` N; writes
    out_dir/report.json (15 rollouts: cheap, so not resumable; an existing report is kept
    unless ``overwrite``).  ``model``: the arm (``--model``: a model folder or a scene file;
    None: the source folder's, else the shipped one)."""
    if not (np.isfinite(load_n) and 0.0 < load_n <= 1.0):
        raise UserInputError(f"--force-n {load_n!r} N; allowed: 0 < F <= 1 N")
    out_dir = pathlib.Path(out_dir)
    out_folder(out_dir, ["report.json"], overwrite)
    config = ExperimentConfig() if source is None else read_config(source)
    if config is None:
        raise UserInputError(f"{source} holds no config.json: not a reproduce output folder")
    config = config.replace(evaluator="physics")
    if model is not None:
        config = config.replace(**task.model_settings(model))
    demo = task.demonstration(config)
    policy, label = demo.policy, "imitation"
    if source is not None:
        from stiffflop_learning.experiment.search.history import load_rwr_search

        policy, label = load_rwr_search(source, 0).best[0], f"best policy of RWR run 0 of {source}"
    cc = demo.decoder.cc(policy)
    k_max = task.arm_params(config).jamming.k_max  # the arm's own, a user's folder's too
    plans, variance = schedules(demo, cc.shape[1], k_max)
    results = play_schedules(config, demo, cc, plans, load_n)
    report = {
        "policy": label,
        "force_n": load_n,
        "disturbances_s": {k: [s, e] for k, (s, e) in DISTURBANCES.items()},
        "window_after_s": WINDOW_AFTER,
        "windows_s": disturbance_windows(config.motion_duration),
        "k_max": k_max,
        "t": demo.t.tolist(),
        "variance": variance.tolist(),
        "schedule": plans["variability"].tolist(),
        "mean_v": plans["variability"].mean(axis=0).tolist(),
        "results": results,
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out_dir / "report.json", report)
    return report


def play_schedules(config: ExperimentConfig, demo, cc: np.ndarray, plans: dict, load_n: float):
    """Each schedule of ``plans`` (name -> v (n_t, K) on ``demo.t``) played with the module
    targets ``cc`` on the experiment's arm (``config``), undisturbed and under every
    disturbance of ``load_n`` N: name -> ``tip_error_rows``, the undisturbed row with the
    chambers' share at a bound, the tip error every 0.2 s and the goal distances."""
    physics = PhysicsEvaluator(demo.goal, config)  # the experiment's arm and timing
    model, controller = physics.model, physics.controller
    times = config.motion_duration * demo.t
    results = {}
    for name, stiffness in plans.items():
        calm = physics.run(cc, demo.t, stiffness=stiffness)
        tips = np.stack([np.interp(times, calm.time, calm.tip[:, i]) for i in range(3)], -1)
        pushed = {
            label_d: physics.run(
                cc, demo.t, stiffness=stiffness, tip_force=tip_load(times, start, end, load_n)
            )
            for label_d, (start, end) in DISTURBANCES.items()
        }
        row = tip_error_rows(calm, pushed, config.motion_duration)
        row["undisturbed"]["chamber_at_limit_fraction"] = _at_limit(model, controller, calm)
        error = 1e3 * np.linalg.norm(calm.tip - calm.tip_target, axis=-1)
        row["undisturbed"]["tip_error_mm_every_0.2_s"] = [
            float(np.interp(at, calm.time, error)) for at in np.arange(0.0, 2.01, 0.2)
        ]
        row["undisturbed"]["goal_distances_mm"] = _goal_distances(demo, tips)
        results[name] = row
    return results


def mean_window_error(row: dict) -> float:
    """The mean over the disturbances of a schedule's tip error RMS (mm) in their windows,
    under their loads: the figure the schedules are compared by."""
    return float(np.mean([row[label]["window_rms_mm"] for label in DISTURBANCES]))


def _at_limit(model, controller, record) -> float:
    """Fraction of recorded steps with a chamber command at its range's bound (within 1 Pa)."""
    chambers = controller.layout.actuators.ravel()
    low, high = model.actuator_ctrlrange[chambers].T
    ctrl = record.ctrl[:, chambers]
    return float(np.mean(np.any((ctrl <= low + 1.0) | (ctrl >= high - 1.0), axis=1)))


def _goal_distances(demo, tips: np.ndarray) -> list[float]:
    from stiffflop_learning import pipeline

    goal = pipeline.goal_from_tip_path(tips, demo.t)
    return (1e3 * pipeline.goal_distances(goal, demo.goal)).tolist()


def add_arguments(parser):
    """Options of ``stiffflop variability``."""
    parser.add_argument("--out", type=pathlib.Path, required=True, help="output folder")
    parser.add_argument(
        "--from",
        dest="source",
        type=pathlib.Path,
        default=None,
        help="play the best policy of RWR run 0 of this reproduce folder (default: the imitation)",
    )
    parser.add_argument(
        "--force-n",
        type=float,
        default=FORCE,
        help=f"tip load of the disturbances, N (default: {FORCE})",
    )
    parser.add_argument("--force", action="store_true", help="replace an existing report.json")
    parser.add_argument(
        "--model",
        default=None,
        help="your arm: a model folder or a scene file (default: the --from folder's, else the "
        "shipped arm)",
    )
    return parser


def main(args) -> int:
    """Run from parsed arguments and print ``summary_lines``: the windows, then one line per
    schedule."""
    report = measure_variability(
        args.out,
        source=args.source,
        load_n=args.force_n,
        overwrite=args.force,
        model=args.model,
    )
    for line in summary_lines(report):
        print(line)
    return 0


if (
    __name__ == "__main__"
):  # python -m stiffflop_learning.experiment.studies.variability, until the CLI has it
    from stiffflop_learning.experiment.studies.new_goals import run_as_script

    run_as_script(add_arguments, main, __doc__)

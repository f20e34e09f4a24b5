"""Tip-error figures of the controller on the physics: the regression suite's numbers.

- ``random_feasible_targets``: seeded per-module targets [L, alpha, beta] drawn
  uniformly in the paper's workspace (L0 <= L <= 1.8 L0, 0 <= beta <= 2 pi/3,
  any alpha), kept only if the controller would not clip them (pressures within
  [0, p_max] with its margin, gravity included) and if the pose is statically
  stable under those pressures (``CCController.static_stability`` > 0): a pose
  that gravity tips over cannot be held, whatever the controller.
- ``static_tip_errors``: each target held from the straight home pose for
  ``hold`` seconds, gravity on; the final tip error in mm.
- ``dynamic_tip_error``: the ``sweep`` demo (both modules sweep alpha through
  2 pi at beta = pi/3 over 3 s while L oscillates), after a 1 s settle at its
  first target; the run summary.

``tests/probes/tip_error_thresholds.json`` stores the thresholds the tests assert;
``stiffflop tip-errors`` (default ``--targets 100``) measures the full figures.
"""

from __future__ import annotations

import time

import numpy as np

from stiffflop_sim.control.controller import CCController
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.run import RunOptions, Trajectory, demo_trajectory, run

__all__ = [
    "dynamic_sweep",
    "dynamic_tip_error",
    "random_feasible_targets",
    "static_tip_errors",
    "tip_error_report",
]


def random_feasible_targets(controller: CCController, n: int, *, seed: int) -> np.ndarray:
    """(n, K, 3) targets the controller accepts unclipped; same seed, same targets."""
    if n < 1:
        raise UserInputError(f"n={n} targets requested; need at least 1")
    rng = np.random.default_rng(seed)
    rest = controller.map.rest_length
    k = controller.layout.n_modules
    out = []
    for _ in range(1000 * n):
        cc = np.stack(
            [
                rng.uniform(rest, (1 + controller.max_elongation) * rest),
                rng.uniform(-np.pi, np.pi, k),
                rng.uniform(0.0, controller.max_beta, k),
            ],
            axis=-1,
        )
        if controller.make_feasible(cc[None])[1] == 0 and controller.static_stability(cc) > 0:
            out.append(cc)
            if len(out) == n:
                return np.array(out)
    raise RuntimeError(f"found only {len(out)} feasible targets in {1000 * n} draws")


def static_tip_errors(
    model, targets: np.ndarray, *, hold: float = 2.0, controller: CCController | None = None
) -> np.ndarray:
    """Final tip error (mm) after holding each target (n, K, 3) for ``hold`` s."""
    ctl = controller or CCController(model)
    errors = np.empty(len(targets))
    for i, cc in enumerate(targets):
        record = run(ctl, Trajectory(np.zeros(1), cc[None]), RunOptions(duration=hold))
        errors[i] = record.summary["tip_error_mm"]["final"]
    return errors


def dynamic_sweep(model, *, controller: CCController | None = None):
    """The ``RunRecord`` of the ``sweep`` demo after a 1 s settle at its first target."""
    ctl = controller or CCController(model)
    t, cc = demo_trajectory(
        "sweep", n_modules=ctl.layout.n_modules, rest_length=float(ctl.map.rest_length[0])
    )
    return run(ctl, Trajectory(t, cc), RunOptions(settle=1.0))


def dynamic_tip_error(model, *, controller: CCController | None = None) -> dict:
    """Summary of ``dynamic_sweep``."""
    return dynamic_sweep(model, controller=controller).summary


def tip_error_report(controller: CCController, *, n_targets: int, seed: int, hold: float) -> tuple:
    """``stiffflop tip-errors``' figures on ``controller``'s arm: (report, errors, sweep).

    ``n_targets`` random feasible static targets (``seed``), each held ``hold`` s: the final
    tip errors (n_targets,) mm and their median, 95th percentile, max and mean; and the
    dynamic sweep (``dynamic_sweep``): its RMS/max tip error, clipped targets and real-time
    factor.  ``report`` is the JSON the command writes.
    """
    ctl, model = controller, controller.model
    start = time.perf_counter()
    targets = random_feasible_targets(ctl, n_targets, seed=seed)
    errors = static_tip_errors(model, targets, hold=hold, controller=ctl)
    static_wall = time.perf_counter() - start
    sweep = dynamic_sweep(model, controller=ctl)
    dynamic = sweep.summary
    report = {
        "static": {
            "n_targets": int(n_targets),
            "seed": int(seed),
            "hold_s": hold,
            "final_tip_error_mm": {
                "median": float(np.median(errors)),
                "p95": float(np.percentile(errors, 95)),
                "max": float(errors.max()),
                "mean": float(errors.mean()),
            },
            "wall_time_s": static_wall,
        },
        "dynamic_sweep": {
            "tip_error_mm": dynamic["tip_error_mm"],
            "n_clipped_targets": dynamic["n_clipped_targets"],
            "real_time_factor": dynamic["real_time_factor"],
        },
    }
    return report, errors, sweep

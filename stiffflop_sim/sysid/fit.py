"""Fit an arm's parameters to measured tip paths with ``mujoco.sysid``.

The parameters are ``mujoco.sysid.Parameter`` entries of a ``ParameterDict``, named by their
``describe`` keys and held in fit units (kPa, ms: values of order 1-100, so the optimizer's
relative finite-difference steps suit each).  The residual has the signature of
``mujoco.sysid.build_residual_fn``'s (``(x, params) -> (residuals, preds, records)``, ``x``
one point (n,) or the optimizer's batch of finite-difference points (n, m)); it is written
here rather than built by ``build_residual_fn``, because our rollout does not fit its
``sysid_rollout``: the jamming ctrl depends on the state when a module locks (``JamLock``), the
transport delay shifts the commands, and the model is compiled from ``RobotParams`` by the
generator (the elastic modulus sets every joint's stiffness, damping and jamming gain).  Each
point's rollouts (one per experiment) run in a process pool; the residual is assembled in
task order, so it is the same for any worker count.  ``mujoco.sysid.optimize`` (its
``"mujoco"`` least-squares backend, box bounds) fits, and ``mujoco.sysid.calculate_intervals``
gives the 95 % intervals from a finite-difference Jacobian at the optimum
(``mujoco.minimize.jacobian_fd``) and the residual's variance.

Residual: simulated minus measured tip, in mm, every sample and axis of every experiment.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import multiprocessing
import os
import sys

import numpy as np

from stiffflop_sim.errors import UserInputError
from stiffflop_sim.params import RobotParams
from stiffflop_sim.sysid.rollout import fit_model, predicted_tip

__all__ = ["DEFAULT_FIT", "FITTABLE", "Identification", "default_keys", "fit", "parse_fit_keys"]

# describe key -> (factor from fit units to SI, fit unit, lower, upper bound in fit units)
FITTABLE = {
    "material.youngs_modulus": (1e3, "kPa", 5.0, 2000.0),
    "material.damping_time": (1e-3, "ms", 0.0, 100.0),
    "pneumatic.tau": (1e-3, "ms", 0.0, 300.0),
    "pneumatic.delay": (1e-3, "ms", 0.0, 100.0),
    "jamming.k_max": (1.0, "", 1.0, 10.0),
}
DEFAULT_FIT = (
    "material.youngs_modulus",
    "material.damping_time",
    "pneumatic.tau",
    "pneumatic.delay",
)
_EPS = 1e-6  # relative finite-difference step of the fit units


def default_keys(experiments) -> tuple[str, ...]:
    """The keys fitted without ``--fit``: ``DEFAULT_FIT``, and ``jamming.k_max`` when any
    experiment jams (v > 0)."""
    jammed = any(exp.jammed for exp in experiments)
    return DEFAULT_FIT + (("jamming.k_max",) if jammed else ())


def parse_fit_keys(text: str, experiments) -> tuple[str, ...]:
    """``--fit KEY,...`` as keys of ``FITTABLE``, or one line listing the allowed."""
    keys = tuple(key.strip() for key in text.split(",") if key.strip())
    unknown = [key for key in keys if key not in FITTABLE]
    if unknown or not keys:
        raise UserInputError(
            f"--fit {text!r}: unknown key {', '.join(map(repr, unknown)) or '(none given)'}; "
            f"allowed: {', '.join(FITTABLE)}"
        )
    if "jamming.k_max" in keys and not any(exp.jammed for exp in experiments):
        raise UserInputError(
            "--fit jamming.k_max needs an experiment that jams (a v_i column above 0)"
        )
    return tuple(dict.fromkeys(keys))


def _with(base: RobotParams, keys, values) -> RobotParams:
    """``base`` with ``keys`` set to ``values`` (fit units)."""
    changes = {
        key.replace(".", "__"): float(value) * FITTABLE[key][0]
        for key, value in zip(keys, values, strict=True)
    }
    return base.replace(**changes)


# ---- the rollouts, in this process or a pool ----------------------------------------------
_WORK = {}  # in each worker: "base", "keys", "experiments", "models"


def _init(base, keys, experiments) -> None:
    _WORK.update(base=base, keys=keys, experiments=experiments, models={})


def _tip(task) -> np.ndarray:
    values, index = task
    params = _with(_WORK["base"], _WORK["keys"], values)
    models = _WORK["models"]
    # the rollouts of one point share its compiled model (those of other points rarely recur)
    key = tuple(values)
    if key not in models:
        models.clear()
        models[key] = fit_model(params)
    return predicted_tip(params, _WORK["experiments"][index], models[key])


class _Rollouts:
    """Tip paths of many parameter points, in a process pool of ``workers`` (1: here)."""

    def __init__(self, base, keys, experiments, workers: int):
        self.n_experiments = len(experiments)
        _init(base, keys, experiments)
        self.pool = None
        if workers > 1:
            method = "fork" if sys.platform.startswith("linux") else "spawn"
            self.pool = concurrent.futures.ProcessPoolExecutor(
                max_workers=workers,
                mp_context=multiprocessing.get_context(method),
                initializer=_init,
                initargs=(base, keys, experiments),
            )

    def tips(self, points: np.ndarray) -> list[list[np.ndarray]]:
        """[point][experiment] -> (T, 3) m, for ``points`` (m, n) in fit units."""
        tasks = [(tuple(p), i) for p in points for i in range(self.n_experiments)]
        run = map if self.pool is None else self.pool.map
        flat = list(run(_tip, tasks))
        n = self.n_experiments
        return [flat[j * n : (j + 1) * n] for j in range(len(points))]

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(cancel_futures=True)


@dataclasses.dataclass
class Identification:
    """The fit's outcome: values and 95 % intervals in SI units, per describe key."""

    params: RobotParams  # the base arm with the fitted values
    values: dict  # key -> {"value", "low", "high", "unit", "start"}
    rms_before: float  # mm, every sample and axis
    rms_after: float  # mm
    tips_before: list  # per experiment, (T, 3) m
    tips_after: list
    evaluations: int


def _residuals(tips_of_point, experiments) -> list[np.ndarray]:
    return [
        (sim - exp.tip).ravel() * 1e3 for sim, exp in zip(tips_of_point, experiments, strict=True)
    ]


def fit(base: RobotParams, experiments, keys, workers: int | None = None, log=None):
    """Fit ``keys`` (``FITTABLE``) of the arm ``base`` to ``experiments``; ``Identification``.
    ``workers``: rollout processes (default: the CPUs, at most 8); ``log``: a text stream for
    the optimizer's iterations (default: none)."""
    import io

    from mujoco import minimize, sysid

    if not hasattr(sysid, "ParameterDict"):  # mujoco.sysid without its optional dependencies
        raise UserInputError(
            "stiffflop identify needs mujoco's sysid extra: pip install 'stiffflop-sim[sysid]' "
            "(or 'mujoco[sysid]')"
        )
    workers = max(1, min(os.cpu_count() or 1, 8) if workers is None else workers)
    start = {key: getattr(getattr(base, key.split(".")[0]), key.split(".")[1]) for key in keys}
    params = sysid.ParameterDict()
    for key in keys:
        factor, _unit, low, high = FITTABLE[key]
        value = min(max(start[key] / factor, low), high)
        params.add(sysid.Parameter(key, value, low, high))
    params.move_off_bounds()
    rollouts = _Rollouts(base, keys, experiments, workers)
    count = [0]

    def residual_fn(x, _params):
        points = np.asarray(x, dtype=float)
        batch = points.reshape(points.shape[0], -1).T  # (m, n)
        count[0] += len(batch)
        per_point = [_residuals(tips, experiments) for tips in rollouts.tips(batch)]
        if points.ndim == 1:
            return per_point[0], None, None
        return (
            [np.stack([p[e] for p in per_point], axis=1) for e in range(len(experiments))],
            None,
            None,
        )

    try:
        x0 = params.as_vector()
        before = rollouts.tips(x0[None])[0]
        opt, _result = sysid.optimize(
            params, residual_fn, optimizer="mujoco", verbose=False,
            max_iters=50, eps=_EPS, output=io.StringIO() if log is None else log,
        )  # fmt: skip
        x = opt.as_vector()
        lo, hi = params.get_bounds()
        after = rollouts.tips(x[None])[0]
        r_star = _residuals(after, experiments)
        flat = np.concatenate(r_star)
        jac, _ = minimize.jacobian_fd(
            residual=lambda pts: np.concatenate(residual_fn(pts, opt)[0]),
            x=x.reshape(-1, 1),
            r=flat.reshape(-1, 1),
            eps=_EPS,
            n_res=0,
            bounds=[lo.reshape(-1, 1), hi.reshape(-1, 1)],
        )
        _sigma, half = sysid.calculate_intervals(r_star, np.asarray(jac))
    finally:
        rollouts.close()
    values = {}
    for key, value, width, x_start in zip(keys, x, half, x0, strict=True):
        factor, unit = FITTABLE[key][:2]
        values[key] = {
            "value": float(value * factor),
            "low": float((value - width) * factor),
            "high": float((value + width) * factor),
            "start": float(x_start * factor),
        }
    rms = [
        float(np.sqrt(np.mean(np.concatenate(_residuals(t, experiments)) ** 2)))
        for t in (before, after)
    ]
    return Identification(
        params=_with(base, keys, x),
        values=values,
        rms_before=rms[0],
        rms_after=rms[1],
        tips_before=before,
        tips_after=after,
        evaluations=count[0],
    )

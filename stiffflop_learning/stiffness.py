"""Stiffness from the demonstration's variability: a jamming schedule v(t) per module from GMR.

The paper's future work: "the variability information could then be exploited to regulate the
stiffness and damping of the robot".  Here the variability is the GMR covariance of the
DS-GMR model (eq. 3) over the attractor surfaces, y | (t, s), and the robot's stiffness is the
jamming input v in [0, 1] of each module (k(v) = 1 + (k_max - 1) v times its elastic stiffness,
``stiffflop_sim.params.JammingParams``).  Pure numpy; no robot numbers of its own.

Variance per module (``module_variance``).  Module k of K takes the arm-index range
s in [k/K, (k+1)/K] (``retarget.to_modules`` splits the links so).  Its variance at t is the
mean over the grid points s of that range of trace(Sigma_y(t, s)) / D: the GMR covariance of
the D surface channels, in the model's scaled units (every channel has the same std over the
demonstration, ``pipeline.CHANNEL_STD``, so the trace weighs them alike).  With one
demonstration this is the spread the local-linear Gaussian pieces leave around the surface plus
the spread between overlapping pieces ("total" GMR covariance): large where the movement
changes faster than the model follows (the travelling bend), small where it is regular.

Several demonstrations (``module_tip_spread``, ``schedule_from_spread``).  With D
demonstrations of one movement, each retargeted to the K modules, the spread is physical: the
variance over the demonstrations of each module's end point in its own base frame (m^2; the
constant-curvature arc end of [L, alpha, beta]).  ``schedule_from_spread`` maps it against a
tolerance instead of the smallest variance: k(t) = clip(k_max tol^2 / var(t), 1, k_max), so a
module is fully stiff wherever the demonstrations agree within tol / sqrt(k_max) and soft
where they disagree by tol or more, whatever the most certain instant happens to be.

Mapping (``schedule_from_variance``).  Stiffness proportional to precision, the rule of
variance-based impedance (Calinon, Sardellitti and Caldwell 2010, IROS: stiffness from the
inverse covariance of the demonstrations; stiff where the demonstrations agree, compliant where
they vary):

    k(t) = k_max * var_min / var(t),   v(t) = clip((k(t) - 1) / (k_max - 1), 0, 1)

var_min is the smallest variance of any module at any time, so the most certain instant gets
the jamming's full k_max; a variance k_max times that or more gets k = 1 (v = 0, soft).  The
precision ratio the robot can express is the jamming's own range, 1 to k_max, and the mapping
uses all of it.  v is non-increasing in the variance and lies in [0, 1] by construction.
"""

from __future__ import annotations

import numpy as np

from stiffflop_learning.gmm import GMM
from stiffflop_learning.gmr import gmr

__all__ = [
    "module_ends",
    "module_tip_spread",
    "module_variance",
    "schedule_from_spread",
    "schedule_from_variance",
    "variability_schedule",
]


def module_variance(gmm: GMM, t: np.ndarray, s: np.ndarray, n_modules: int) -> np.ndarray:
    """Mean GMR variance per output channel over each module's s range: (n_t, K).

    ``gmm`` is a DS-GMR model's GMM over [t, s, y] (inputs dims 0, 1); t (n_t,), s (n_s,) in
    [0, 1]; every module needs at least one s inside its range."""
    t, s = np.asarray(t, dtype=float), np.asarray(s, dtype=float)
    if isinstance(n_modules, bool) or not isinstance(n_modules, int | np.integer) or n_modules < 1:
        raise ValueError(f"n_modules={n_modules!r}; must be an integer >= 1")
    grid_t, grid_s = np.meshgrid(t, s, indexing="ij")
    inputs = np.column_stack([grid_t.ravel(), grid_s.ravel()])
    out_dims = tuple(range(2, gmm.dim))
    _, cov = gmr(gmm, inputs, (0, 1), out_dims)
    trace = np.trace(cov, axis1=1, axis2=2).reshape(t.size, s.size) / len(out_dims)
    module = np.minimum((s * n_modules).astype(int), n_modules - 1)  # s = 1 is the last module's
    counts = np.bincount(module, minlength=n_modules)
    if np.any(counts == 0):
        raise ValueError(f"the s grid ({s.size} points) leaves a module without a point")
    return np.stack([trace[:, module == k].mean(axis=1) for k in range(n_modules)], axis=1)


def schedule_from_variance(variance: np.ndarray, k_max: float) -> np.ndarray:
    """v in [0, 1], same shape as ``variance`` (> 0): k = k_max var_min / var (module docstring)."""
    variance = np.asarray(variance, dtype=float)
    if variance.size == 0 or not np.all(np.isfinite(variance)) or np.any(variance <= 0.0):
        raise ValueError("variance must be a non-empty array of finite values > 0")
    if not (np.isfinite(k_max) and k_max > 1.0):
        raise ValueError(f"k_max={k_max!r}; the jamming's stiffness ratio must be finite and > 1")
    k = k_max * variance.min() / variance  # stiffness ratio proportional to precision
    return np.clip((k - 1.0) / (k_max - 1.0), 0.0, 1.0)


def variability_schedule(
    gmm: GMM, t: np.ndarray, s: np.ndarray, n_modules: int, k_max: float
) -> np.ndarray:
    """The jamming schedule v (n_t, K) of a DS-GMR model's GMM: variance, then mapping."""
    return schedule_from_variance(module_variance(gmm, t, s, n_modules), k_max)


def module_ends(cc: np.ndarray) -> np.ndarray:
    """Each module's end point (..., 3) m in its own base frame, from [L, alpha, beta] (..., 3)."""
    cc = np.asarray(cc, dtype=float)
    length, alpha, beta = cc[..., 0], cc[..., 1], cc[..., 2]
    # the arc end (L / beta) [(1 - cos b) cos a, (1 - cos b) sin a, sin b]; L (0, 0, 1) at b = 0
    safe = np.where(np.abs(beta) > 1e-9, beta, 1.0)
    radius = np.where(np.abs(beta) > 1e-9, length / safe, 0.0)
    chord = np.where(np.abs(beta) > 1e-9, 1.0 - np.cos(beta), 0.0)
    axial = np.where(np.abs(beta) > 1e-9, radius * np.sin(beta), length)
    return np.stack([radius * chord * np.cos(alpha), radius * chord * np.sin(alpha), axial], -1)


def module_tip_spread(cc: np.ndarray) -> np.ndarray:
    """Variance (n_t, K) m^2 over D demonstrations of each module's end point in its own base
    frame (``module_ends``), from their module variables cc (D, n_t, K, 3) [L, alpha, beta]."""
    cc = np.asarray(cc, dtype=float)
    if cc.ndim != 4 or cc.shape[-1] != 3 or cc.shape[0] < 2:
        raise ValueError(f"cc must be (D >= 2, n_t, K, 3); got {cc.shape}")
    ends = module_ends(cc)
    return ((ends - ends.mean(axis=0)) ** 2).sum(axis=-1).mean(axis=0)


def schedule_from_spread(variance: np.ndarray, k_max: float, tolerance: float) -> np.ndarray:
    """v in [0, 1] from a spread (m^2, > 0): k = clip(k_max tol^2 / var, 1, k_max) (module
    docstring), ``tolerance`` in m."""
    variance = np.asarray(variance, dtype=float)
    if variance.size == 0 or not np.all(np.isfinite(variance)) or np.any(variance <= 0.0):
        raise ValueError("variance must be a non-empty array of finite values > 0")
    if not (np.isfinite(k_max) and k_max > 1.0):
        raise ValueError(f"k_max={k_max!r}; the jamming's stiffness ratio must be finite and > 1")
    if not (np.isfinite(tolerance) and tolerance > 0.0):
        raise ValueError(f"tolerance={tolerance!r} m; must be finite and > 0")
    k = np.clip(k_max * tolerance**2 / variance, 1.0, k_max)
    return (k - 1.0) / (k_max - 1.0)

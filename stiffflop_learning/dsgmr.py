"""DS-GMR: surface attractors over time and arm-index (Malekzadeh, Calinon et al. 2014).

Notation
--------
t      normalised time index in [0, 1], grid (n_t,), strictly increasing.
s      arm-index in [0, 1] (0 = base, 1 = tip), grid (n_s,).
x      observed surfaces x(t, s), shape (n_t, n_s, D); for the octopus D = 4 channels
       [theta_z, theta_y, theta_x, delta_L].
y      attractor surfaces, same shape as x.
kP, kV stiffness and damping of the virtual spring-damper acting along t for every s.

Eq. (1):  x_dd = kP (y - x) - kV x_d   <=>   y = x_dd / kP + (kV / kP) x_d + x,
          derivatives over t for each s (np.gradient, edge_order=2, on the t grid).
Eq. (2):  a GMM is fitted to xi = [t, s, y] (D + 2 columns).
Eq. (3):  GMR gives y(t, s) ~ N(mean, cov) from inputs (t, s).
Eq. (4):  reproduction by double integration over t of x_dd = kP (y - x) - kV x_d.
Endnote a: the evolution is semi-2-D: the profile over s at t = 0 is obtained first (the GMR
          attractor at t = 0, or a given x0), then every s evolves over t (vectorised over s).

Time unit and gains
-------------------
The dynamical system integrates in the normalised time unit of t (the whole movement lasts 1).
PbDlib's DS-GMR demo used kP = 100 with dt = 0.01 over 100 steps, i.e. the same kP in a movement of
unit duration, so the default is ``DEFAULT_KP = 100`` (natural frequency omega = sqrt(kP) = 10 per
movement).  The paper sets the damping "with a critical damping constraint", so the default is
kV = 2 sqrt(kP) = 20 (PbDlib's demo used sqrt(2 kP), damping ratio 0.71, which overshoots).
With these gains a position perturbation e0 decays as e0 (1 + omega tau) exp(-omega tau): to 4.0 %
after half a movement.  The reproduction error is set by how well GMR fits y, not by kP: on the
4-channel test surface with K = 3 the RMS error is 0.041, 0.034, 0.032, 0.024, 0.024 for
kP = 25, 50, 100, 200, 400, so PbDlib's value is kept.

Integration
-----------
Between consecutive nodes the attractor is taken piecewise-linear in t (first-order hold) and the
linear ODE is solved exactly over each step with the matrix exponential of the augmented system
[x, x_d, y, y_d] (so it is unconditionally stable for any kP, kV and step).  ``substeps`` nodes
per grid interval sample the attractor more finely: DSGMR.reproduce evaluates GMR there directly;
integrate_attractor interpolates the given y with a cubic spline along t.  The hold error falls as
(step / substeps)^2: with the exact attractor of the test surface the maximum error is 3.9e-5
(substeps=1) and 2.4e-6 (4) on a 101-point grid, 3.9e-3 and 2.6e-4 on an 11-point grid; the
default is 4.

The ODE is linear and its gains are constant, so x on the grid is a fixed linear map of
(x0, xd0, the attractor at the fine nodes, the perturbation's jumps): ``_response`` builds it once
per (grid, substeps, kP, kV) from the step matrices and caches it, and a reproduction is one
matrix product (the same numbers as stepping node by node, to round-off: 2e-15 on the
experiment's grid).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.linalg import expm

from stiffflop_learning.gmm import GMM
from stiffflop_learning.gmr import condition, gmr

DEFAULT_KP = 100.0  # PbDlib DS-GMR demo, in a movement of unit duration (see module docstring)
DEFAULT_SUBSTEPS = 4  # cuts the first-order-hold error ~16x (3.9e-5 -> 2.4e-6, 101-point grid)

Perturbation = Callable[[int, float], "np.ndarray | None"] | tuple[int, np.ndarray]


def critical_damping(kp: float) -> float:
    """kV = 2 sqrt(kP): the critically damped spring-damper (damping ratio 1)."""
    return 2.0 * float(np.sqrt(kp))


def _check_gains(kp: float, kv: float | None) -> tuple[float, float]:
    if not (np.isfinite(kp) and kp > 0.0):
        raise ValueError(f"kp={kp!r}; the stiffness must be finite and > 0")
    kv = critical_damping(kp) if kv is None else kv
    if not (np.isfinite(kv) and kv >= 0.0):
        raise ValueError(f"kv={kv!r}; the damping must be finite and >= 0")
    return float(kp), float(kv)


def _check_grid(values: np.ndarray, name: str, min_len: int = 2) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or values.size < min_len:
        raise ValueError(f"{name} must be 1-D with at least {min_len} points; got {values.shape}")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{name} has non-finite entries")
    if np.any(np.diff(values) <= 0.0):
        raise ValueError(f"{name} must be strictly increasing")
    return values


def attractor_surfaces(x: np.ndarray, t: np.ndarray, kp: float, kv: float | None) -> np.ndarray:
    """Attractor surfaces y (n_t, n_s, D) of eq. (1) from observed surfaces x (n_t, n_s, D).

    ``kv=None`` means critical damping 2 sqrt(kp).  Derivatives are second-order finite
    differences along t (exact for polynomials of degree <= 2).
    """
    kp, kv = _check_gains(kp, kv)
    t = _check_grid(t, "t", min_len=3)
    x = np.asarray(x, dtype=float)
    if x.ndim != 3 or x.shape[0] != t.size:
        raise ValueError(f"x must be (n_t={t.size}, n_s, D); got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("x has non-finite entries")
    x_d = np.gradient(x, t, axis=0, edge_order=2)  # dx/dt for every s
    x_dd = np.gradient(x_d, t, axis=0, edge_order=2)  # d2x/dt2
    return x_dd / kp + (kv / kp) * x_d + x  # y = x_dd / kP + (kV / kP) x_d + x   (eq. 1)


def fine_nodes(t: np.ndarray, substeps: int) -> np.ndarray:
    """Grid t refined with ``substeps`` equal steps per interval; t[j] is node j * substeps."""
    frac = np.arange(substeps) / substeps
    inner = (t[:-1, None] + frac[None, :] * np.diff(t)[:, None]).ravel()
    return np.append(inner, t[-1])


def _step_matrices(steps: np.ndarray, kp: float, kv: float) -> np.ndarray:
    """exp(M h) for every step h, (n, 4, 4); M drives [x, x_d, y, y_d] with y linear in t."""
    m = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],  # d/dt x   = x_d
            [-kp, -kv, kp, 0.0],  # d/dt x_d = kP (y - x) - kV x_d
            [0.0, 0.0, 0.0, 1.0],  # d/dt y   = y_d   (first-order hold)
            [0.0, 0.0, 0.0, 0.0],  # d/dt y_d = 0
        ]
    )
    return expm(steps[:, None, None] * m[None])


@functools.lru_cache(maxsize=8)  # dense: n_t x (n + n_t + 2) floats, 100 kB for the experiment
def _response(t_bytes: bytes, substeps: int, kp: float, kv: float) -> np.ndarray:
    """The linear map of eq. (4) on one grid: x[j] = R[j] @ [x0, xd0, y_0 .. y_(n-1), jump_j].

    Columns: x0, xd0, the attractor at each of the n fine nodes, then a unit position jump at
    each of the n_t grid nodes (the perturbation).  Built once per (grid, substeps, gains) by
    running the step recurrence of ``_step_matrices`` on unit sources (the system is linear,
    so x is this weighted sum of its sources), then cached: one rollout is one matrix
    product instead of an expm per step and a Python loop over steps.
    """
    t_nodes = np.frombuffer(t_bytes, dtype=float)
    steps = np.diff(t_nodes)
    trans = _step_matrices(steps, kp, kv)
    n_nodes = t_nodes.size
    n_t = (n_nodes - 1) // substeps + 1
    n_src = 2 + n_nodes + n_t
    eye = np.eye(n_src)
    y_src = eye[2 : 2 + n_nodes]  # y at node i as a source
    slope_src = np.diff(y_src, axis=0) / steps[:, None]  # y_d on step i
    out = np.empty((n_t, n_src))
    pos, vel = eye[0] + eye[2 + n_nodes], eye[1]
    out[0] = pos
    for j in range(1, n_t):
        for i in range((j - 1) * substeps, j * substeps):
            e = trans[i]
            pos, vel = (
                e[0, 0] * pos + e[0, 1] * vel + e[0, 2] * y_src[i] + e[0, 3] * slope_src[i],
                e[1, 0] * pos + e[1, 1] * vel + e[1, 2] * y_src[i] + e[1, 3] * slope_src[i],
            )
        pos = pos + eye[2 + n_nodes + j]  # the jump at node j; the velocity is left as it was
        out[j] = pos
    out.flags.writeable = False
    return out


def _perturbation_at(perturbation: Perturbation | None, index: int, t_value: float, shape):
    if perturbation is None:
        return None
    if callable(perturbation):
        delta = perturbation(index, t_value)
    else:
        p_index, delta = perturbation
        if int(p_index) != index:
            return None
    if delta is None:
        return None
    delta = np.asarray(delta, dtype=float)
    if delta.shape != shape:
        raise ValueError(f"perturbation delta must have shape {shape}; got {delta.shape}")
    return delta


def _integrate(
    y_nodes: np.ndarray,
    t_nodes: np.ndarray,
    substeps: int,
    x0: np.ndarray,
    xd0: np.ndarray,
    kp: float,
    kv: float,
    perturbation: Perturbation | None,
) -> np.ndarray:
    """Exact first-order-hold integration of eq. (4); returns x at every substeps-th node.

    x = R @ sources with the cached linear map R of ``_response``; the jump columns enter
    only when a perturbation gives a delta (the perturbation is called at every grid index,
    in order, as a step-by-step integration would).
    """
    response = _response(np.ascontiguousarray(t_nodes).tobytes(), substeps, kp, kv)
    n_nodes, n_t = t_nodes.size, response.shape[0]
    shape = x0.shape
    jumps = []
    if perturbation is not None:
        deltas = [
            _perturbation_at(perturbation, j, t_nodes[j * substeps], shape) for j in range(n_t)
        ]
        jumps = [(j, delta) for j, delta in enumerate(deltas) if delta is not None]
    start = np.stack([x0, xd0]).reshape(2, -1)
    out = response[:, :2] @ start + response[:, 2 : 2 + n_nodes] @ y_nodes.reshape(n_nodes, -1)
    if jumps:
        jump_sizes = np.zeros((n_t,) + shape)
        for j, delta in jumps:
            jump_sizes[j] = delta
        out += response[:, 2 + n_nodes :] @ jump_sizes.reshape(n_t, -1)
    return out.reshape((n_t,) + shape)


def _initial_state(x0, xd0, default_x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    shape = default_x0.shape
    x0 = default_x0 if x0 is None else np.asarray(x0, dtype=float)
    xd0 = np.zeros(shape) if xd0 is None else np.asarray(xd0, dtype=float)
    for name, arr in (("x0", x0), ("xd0", xd0)):
        if arr.shape != shape:
            raise ValueError(f"{name} must have shape (n_s, D) = {shape}; got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} has non-finite entries")
    return x0, xd0


def _check_substeps(substeps: int) -> int:
    if not (isinstance(substeps, (int, np.integer)) and substeps >= 1):
        raise ValueError(f"substeps={substeps!r}; must be an int >= 1")
    return int(substeps)


def integrate_attractor(
    y: np.ndarray,
    t: np.ndarray,
    kp: float,
    kv: float | None,
    *,
    x0: np.ndarray | None = None,
    xd0: np.ndarray | None = None,
    perturbation: Perturbation | None = None,
    substeps: int = DEFAULT_SUBSTEPS,
) -> np.ndarray:
    """Reproduce x (n_t, n_s, D) from given attractor surfaces y (n_t, n_s, D) by eq. (4).

    x0 defaults to y[0] (the profile over s at t = 0, endnote a), xd0 to zeros.
    ``perturbation``: (t_index, delta (n_s, D)) or a callable (t_index, t) -> delta or None;
    delta is added to x at that grid index and the integration continues from there.
    """
    kp, kv = _check_gains(kp, kv)
    t = _check_grid(t, "t")
    y = np.asarray(y, dtype=float)
    if y.ndim != 3 or y.shape[0] != t.size:
        raise ValueError(f"y must be (n_t={t.size}, n_s, D); got {y.shape}")
    if not np.all(np.isfinite(y)):
        raise ValueError("y has non-finite entries")
    substeps = _check_substeps(substeps)
    t_nodes = fine_nodes(t, substeps)
    y_nodes = y if substeps == 1 else CubicSpline(t, y, axis=0)(t_nodes)
    x0, xd0 = _initial_state(x0, xd0, y[0])
    return _integrate(y_nodes, t_nodes, substeps, x0, xd0, kp, kv, perturbation)


class DSGMR:
    """Surface-attractor DS-GMR model: GMM over xi = [t, s, y], GMR for y(t, s), DS for x.

    Parameters
    ----------
    n_components : Gaussians in the GMM (the paper: 3; PbDlib demos: 3 to 5).
    kp : stiffness kP in the normalised time unit (default 100, see module docstring).
    kv : damping kV; None gives critical damping 2 sqrt(kp).
    reg : covariance regularisation of the GMM (PbDlib 1e-4).
    seed : seed of the GMM's k-means++ initialisation.

    After fit: ``gmm`` (fitted GMM over D + 2 dims), ``n_channels`` (D).
    """

    in_dims = (0, 1)  # xi = [t, s, y]: inputs (t, s)

    def __init__(
        self,
        n_components: int = 3,
        *,
        kp: float = DEFAULT_KP,
        kv: float | None = None,
        reg: float = 1e-4,
        n_init: int = 1,
        seed: int | None = None,
    ) -> None:
        self.kp, self.kv = _check_gains(kp, kv)
        self.n_components = n_components
        self.reg = reg
        self.n_init = n_init
        self.seed = seed
        self.gmm: GMM | None = None

    @classmethod
    def from_gmm(cls, gmm: GMM, kp: float = DEFAULT_KP, kv: float | None = None) -> DSGMR:
        """A runnable model from a GMM over [t, s, y] (e.g. rebuilt from a policy vector)."""
        if gmm.means is None:
            raise ValueError("gmm is not fitted")
        if gmm.dim < 3:
            raise ValueError(f"gmm has D={gmm.dim}; a [t, s, y] model needs at least 3 dims")
        model = cls(gmm.n_components_, kp=kp, kv=kv, reg=gmm.reg)
        model.gmm = gmm
        return model

    @property
    def n_channels(self) -> int:
        """Number D of surface channels (GMM dimension minus the two inputs t, s)."""
        self._check_fitted()
        return self.gmm.dim - 2

    @property
    def out_dims(self) -> tuple[int, ...]:
        return tuple(range(2, 2 + self.n_channels))

    def _check_fitted(self) -> None:
        if self.gmm is None:
            raise ValueError("DSGMR is not fitted; call fit(t, s, x) or use DSGMR.from_gmm")

    def fit(self, t: np.ndarray, s: np.ndarray, x: np.ndarray) -> DSGMR:
        """Fit to surfaces x (n_t, n_s, D), or several demonstrations (n_demos, n_t, n_s, D)."""
        t = _check_grid(t, "t", min_len=3)
        s = _check_grid(s, "s", min_len=1)
        x = np.asarray(x, dtype=float)
        demos = x[None] if x.ndim == 3 else x
        if demos.ndim != 4 or demos.shape[1:3] != (t.size, s.size):
            raise ValueError(
                f"x must be (n_t={t.size}, n_s={s.size}, D) or (n_demos, n_t, n_s, D); "
                f"got {x.shape}"
            )
        y = np.stack([attractor_surfaces(demo, t, self.kp, self.kv) for demo in demos])
        grid_t, grid_s = np.meshgrid(t, s, indexing="ij")  # (n_t, n_s)
        n_demos, n_ch = demos.shape[0], demos.shape[3]
        inputs = np.broadcast_to(np.stack([grid_t, grid_s], axis=-1), (n_demos, t.size, s.size, 2))
        xi = np.concatenate([inputs, y], axis=-1).reshape(-1, 2 + n_ch)  # xi = [t, s, y]
        self.gmm = GMM(self.n_components, reg=self.reg, n_init=self.n_init, seed=self.seed).fit(xi)
        return self

    def _gmr_grid(self, t: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        grid_t, grid_s = np.meshgrid(t, s, indexing="ij")
        inputs = np.column_stack([grid_t.ravel(), grid_s.ravel()])
        mean, cov = gmr(self.gmm, inputs, self.in_dims, self.out_dims)
        d = self.n_channels
        return mean.reshape(t.size, s.size, d), cov.reshape(t.size, s.size, d, d)

    def attractor(self, t: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """GMR attractor y (n_t, n_s, D) and its covariance (n_t, n_s, D, D) on the t x s grid."""
        self._check_fitted()
        t = _check_grid(t, "t", min_len=1)
        s = _check_grid(s, "s", min_len=1)
        return self._gmr_grid(t, s)

    def reproduce(
        self,
        t: np.ndarray,
        s: np.ndarray,
        *,
        x0: np.ndarray | None = None,
        xd0: np.ndarray | None = None,
        perturbation: Perturbation | None = None,
        substeps: int = DEFAULT_SUBSTEPS,
    ) -> np.ndarray:
        """Reproduced surfaces x (n_t, n_s, D) by eq. (4), semi-2-D as in endnote a.

        The profile over s at t[0] is x0 if given, else the GMR attractor y(t[0], s); the initial
        velocity xd0 defaults to zero (a movement that starts at rest).  Then every s evolves over
        t, with GMR evaluated at ``substeps`` nodes per grid interval.  ``perturbation``: see
        integrate_attractor.
        """
        self._check_fitted()
        t = _check_grid(t, "t")
        s = _check_grid(s, "s", min_len=1)
        substeps = _check_substeps(substeps)
        t_nodes = fine_nodes(t, substeps)
        y_nodes = condition(self.gmm, self.in_dims, self.out_dims).mean_on_grid((t_nodes, s))
        x0, xd0 = _initial_state(x0, xd0, y_nodes[0])
        return _integrate(y_nodes, t_nodes, substeps, x0, xd0, self.kp, self.kv, perturbation)

"""Hand-built DS-GMR motion primitives: bend propagation, elongation, their weighted sum.

Implements "Emulation of octopus motion primitives" of Malekzadeh, Calinon et al. (2014), Figure 7:
the DS-GMR models are set by hand, not fitted.  A primitive is a GMM over xi = [t, s, theta_z,
theta_y, theta_x, Delta L] (``stiffflop_learning.dsgmr`` notation: t, s in [0, 1], surfaces in rad
and m), reproduced by eq. (4).  The movement is planar, in the paper's curvature-elongation space
(theta_x, Delta L): theta_x bends the arm in its y-z plane, theta_z = theta_y = 0.  Pure numpy: the
robot enters only through the ``Arm`` the caller gives.

Arm and units
-------------
``Arm(length, duration, n_links)``: the continuum arm at rest, ``n_links`` links of
Delta L0 = length / n_links (m), and the movement's duration (s).  Link j has arm-index
s_j = j / (n_links - 1) (as ``stiffflop_learning.pipeline``) and its centre at arc position
a(s) = Delta L0 (1/2 + s (n_links - 1)) m; a speed v (m/s) is ds/dt = v T / ((n - 1) Delta L0)
in the normalised units.

Bend propagation (Figure 7a-c): tilted, elongated Gaussians
------------------------------------------------------------
Three Gaussians share one input covariance, elongated along the bend's track
s_track(t) = s0 + c (t + tau) in the (t, s) plane (direction a = (1, c) / |(1, c)|, std
``sigma_a``) and narrow across it (normal n, std d); the ridge Gaussian sits on the track with
theta_x = A, two background Gaussians sit at +-r d along n (r = ``BACKGROUND_OFFSET``) with
theta_x = 0.  Their input covariances being equal, GMR's responsibilities depend only on the
cross-track distance u: h_ridge(u) = 1 / (1 + 2 q cosh(r u / d)), q = exp(-r^2 / 2), so the
attractor is a ridge of theta_x exactly on the track, travelling at c whatever t.  Its full
width at half maximum along s is FWHM = 2 acosh((1 + 4 q) / (2 q)) (d / r) sqrt(1 + c^2)
(= ``width``), and A is set so that the bend's total turn sum_j theta_x (the integral of
curvature over the arm) equals ``turn`` rad while the ridge lies inside the arm.
tau = kV / kP: a critically damped spring-damper follows a ramp kV / kP late (eq. 4), so the
attractor leads by tau and the *reproduced* bend passes s0 + c t; it starts at rest at the
attractor's t = 0 profile, so the first ~tau of the movement is its start-up.  The sign of
``speed`` is the direction: > 0 base to tip, < 0 tip to base; the sign of ``turn`` the side
of the bend.

Elongation (Figure 7d-f): one Gaussian translated in the elongation space
--------------------------------------------------------------------------
Four Gaussians with one diagonal input covariance at (t, s) = (0 or 1, split -+ SPLIT_OFFSET),
all at the rest link length Delta L0 except the proximal one at t = 1, which is translated by
e along Delta L.  The responsibilities factorise into a logistic in t (centred at 1/2 - tau,
the same lead) and one in s (centred at ``split`` = the elongating part's end): Delta L rises
smoothly from Delta L0 to Delta L0 + e in the proximal part only, and e is set so that the
arm's length grows by ``extension`` m at t = 1 (in the attractor).

Weighted combination
--------------------
``combine``: y_w = y_rest + sum_k w_k (y_k - y_rest), the weighted sum of the primitives'
attractor deviations from the rest arm (theta = 0, Delta L = Delta L0).  Eq. (4) is linear in
y and every primitive starts from its attractor at t = 0, so the reproduction is the same
weighted sum of the reproductions: weights (1, 0) give the bend exactly.  (A mixture of both
GMMs would average, not add, the two movements; this is a modelling choice.)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from stiffflop_learning.dsgmr import DSGMR, critical_damping, fine_nodes, integrate_attractor
from stiffflop_learning.gmm import GMM

__all__ = [
    "CHANNELS",
    "Arm",
    "Combination",
    "Primitive",
    "arc_positions",
    "bend_peak",
    "bend_propagation",
    "combine",
    "elongation",
    "peak_speed",
]

CHANNELS = ("theta_z", "theta_y", "theta_x", "delta_L")
THETA_X, DELTA_L = 2, 3  # channel indices: the curvature-elongation space
# DS stiffness per unit movement time, as stiffflop_learning.pipeline.KP (the octopus reach)
KP = 400.0
SUBSTEPS = 4  # fine nodes per grid interval (stiffflop_learning.dsgmr.DEFAULT_SUBSTEPS)
# background Gaussians two cross-track stds from the ridge: h_ridge peaks at 1 / (1 + 2 q) =
# 0.79, so the ridge Gaussian's theta_x lies 1.27x above the surface's peak (at r = 1: 2.2x)
BACKGROUND_OFFSET = 2.0
_Q = math.exp(-0.5 * BACKGROUND_OFFSET**2)
FWHM_PER_D = 2.0 * math.acosh((1.0 + 4.0 * _Q) / (2.0 * _Q)) / BACKGROUND_OFFSET  # FWHM / d
# elongation in time: logistic exp(-(t - t_c) / TIME_STD^2), 10-90 % over 0.27 of the movement,
# 0.17 % of the extension in the attractor at t = 0 (t_c = 0.4 with the lead)
TIME_STD = 0.25
# elongation along the arm: logistic exp(2 SPLIT_OFFSET (s - split) / SPLIT_STD^2), 10-90 % over
# 0.088 of the arm (4 links of 50): 2.7 % of the extension reaches the distal half
SPLIT_OFFSET, SPLIT_STD = 0.25, 0.1
# Stated variability of each Gaussian's outputs (the ellipsoids' third axis; GMR's covariance):
# OUTPUT_STD_FRACTION of the channel's designed amplitude, FLAT_STD (rad, or relative to Delta L0)
# in a channel the primitive leaves at rest.  Neither enters the reproduced mean.
OUTPUT_STD_FRACTION = 0.1
FLAT_STD = 0.002


@dataclasses.dataclass(frozen=True)
class Arm:
    """The continuum arm a primitive moves: rest ``length`` (m) in ``n_links`` equal links,
    over a movement of ``duration`` (s)."""

    length: float
    duration: float
    n_links: int = 50

    def __post_init__(self):
        for name in ("length", "duration"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name}={value!r}; must be finite and > 0 (m, s)")
        if isinstance(self.n_links, bool) or not isinstance(self.n_links, int | np.integer):
            raise ValueError(f"n_links={self.n_links!r}; must be an integer >= 3")
        if self.n_links < 3:
            raise ValueError(f"n_links={self.n_links}; must be an integer >= 3")

    @property
    def link_length(self) -> float:
        """Delta L0 (m)."""
        return self.length / self.n_links

    @property
    def s(self) -> np.ndarray:
        """Arm-index grid (n_links,) of the links."""
        return np.linspace(0.0, 1.0, self.n_links)

    @property
    def rest(self) -> np.ndarray:
        """Surface channels of the straight rest arm (4,): theta = 0, Delta L = Delta L0."""
        return np.array([0.0, 0.0, 0.0, self.link_length])

    def index_from_arc(self, arc: float) -> float:
        """Arm-index s of the link centred at arc position ``arc`` (m) on the rest arm."""
        return (arc / self.link_length - 0.5) / (self.n_links - 1)

    def index_speed(self, speed: float) -> float:
        """ds/dt (per unit movement time) of a speed along the rest arm (m/s)."""
        return speed * self.duration / (self.link_length * (self.n_links - 1))


def _check_t(t) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("t must be a finite, strictly increasing 1-D grid of >= 2 points")
    return t


class _Reproducible:
    """Reproduction by eq. (4) of an attractor ``self.attractor(t)``: GMR evaluated at
    ``SUBSTEPS`` nodes per interval, x0 = y(t[0], s), at rest (as ``DSGMR.reproduce``)."""

    arm: Arm
    kp: float
    kv: float

    def attractor(self, t) -> np.ndarray:  # pragma: no cover - every subclass defines it
        raise NotImplementedError

    def reproduce(self, t) -> np.ndarray:
        """Reproduced surfaces x (n_t, n_links, 4) [theta_z, theta_y, theta_x, Delta L]."""
        t = _check_t(t)
        nodes = fine_nodes(t, SUBSTEPS)
        x = integrate_attractor(self.attractor(nodes), nodes, self.kp, self.kv, substeps=1)
        return x[::SUBSTEPS]


@dataclasses.dataclass(frozen=True)
class Primitive(_Reproducible):
    """One hand-built DS-GMR model: ``name``, its ``arm``, the ``gmm`` over
    [t, s, theta_z, theta_y, theta_x, Delta L] and the gains kP, kV; ``design`` holds the
    parameters it was built from (natural units) and the derived ones."""

    name: str
    arm: Arm
    gmm: GMM
    kp: float
    kv: float
    design: dict

    @property
    def model(self) -> DSGMR:
        return DSGMR.from_gmm(self.gmm, kp=self.kp, kv=self.kv)

    def attractor(self, t) -> np.ndarray:
        """GMR attractor y (n_t, n_links, 4) on the grid t x arm.s (eq. 3)."""
        return self.model.attractor(np.asarray(t, dtype=float), self.arm.s)[0]

    def ellipsoids(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(mean (3,), covariance (3, 3)) per Gaussian in (t, s, theta_x) and (t, s, Delta L)
        pairs: [(theta_x part, Delta L part), ...] for drawing."""
        out = []
        for mean, cov in zip(self.gmm.means, self.gmm.covariances, strict=True):
            parts = []
            for channel in (THETA_X, DELTA_L):
                idx = [0, 1, 2 + channel]
                parts.append((mean[idx], cov[np.ix_(idx, idx)]))
            out.append(tuple(parts))
        return out


@dataclasses.dataclass(frozen=True)
class Combination(_Reproducible):
    """y_w = y_rest + sum_k w_k (y_k - y_rest) of ``primitives`` with ``weights`` (module
    docstring); reproduced by eq. (4) like a primitive."""

    name: str
    primitives: tuple[Primitive, ...]
    weights: tuple[float, ...]

    @property
    def arm(self) -> Arm:
        return self.primitives[0].arm

    @property
    def kp(self) -> float:
        return self.primitives[0].kp

    @property
    def kv(self) -> float:
        return self.primitives[0].kv

    def attractor(self, t) -> np.ndarray:
        rest = self.arm.rest
        y = np.broadcast_to(rest, (np.size(t), self.arm.n_links, 4)).copy()
        for primitive, weight in zip(self.primitives, self.weights, strict=True):
            if weight != 0.0:
                y += weight * (primitive.attractor(t) - rest)
        return y


def _gains(kp: float, kv: float | None) -> tuple[float, float]:
    if not (np.isfinite(kp) and kp > 0):
        raise ValueError(f"kp={kp!r}; must be finite and > 0")
    kv = critical_damping(kp) if kv is None else float(kv)
    if not (np.isfinite(kv) and kv >= 0):
        raise ValueError(f"kv={kv!r}; must be finite and >= 0")
    return float(kp), kv


def _finite(name: str, value: float, unit: str, *, positive: bool = False) -> float:
    if not np.isfinite(value) or (positive and not value > 0):
        raise ValueError(f"{name}={value!r} {unit}; must be finite{' and > 0' if positive else ''}")
    return float(value)


def _ridge_integral() -> float:
    """Integral over x of 1 / (1 + 2 q cosh(r x)): the ridge profile's area in units of d."""
    x = np.linspace(-60.0, 60.0, 240001) / BACKGROUND_OFFSET
    return float(np.trapezoid(1.0 / (1.0 + 2.0 * _Q * np.cosh(BACKGROUND_OFFSET * x)), x))


def bend_propagation(
    arm: Arm,
    *,
    speed: float,
    turn: float,
    width: float,
    start: float | None = None,
    kp: float = KP,
    kv: float | None = None,
) -> Primitive:
    """A bend of total turn ``turn`` (rad) and length ``width`` (m, FWHM along the arm)
    travelling at ``speed`` (m/s; > 0 base to tip, < 0 tip to base) from arc position
    ``start`` (m; default the base for speed >= 0, the tip for speed < 0)."""
    speed = _finite("speed", speed, "m/s")
    turn = _finite("turn", turn, "rad")
    width = _finite("width", width, "m", positive=True)
    kp, kv = _gains(kp, kv)
    if start is None:
        start = 0.0 if speed >= 0 else arm.length
    start = _finite("start", start, "m")
    c = arm.index_speed(speed)
    tau = kv / kp
    s_track0 = arm.index_from_arc(start) + c * tau  # track s(t) = s0 + c (t + tau)
    norm = math.hypot(1.0, c)
    along = np.array([1.0, c]) / norm
    across = np.array([-c, 1.0]) / norm
    fwhm_s = width / (arm.link_length * (arm.n_links - 1))
    d = fwhm_s / (FWHM_PER_D * norm)  # cross-track std; the backgrounds sit r d away
    sigma_a = 0.5 * norm  # half the track's extent over t in [0, 1]: visibly elongated
    cov_in = sigma_a**2 * np.outer(along, along) + d**2 * np.outer(across, across)
    # total turn: sum_j A h(u_j) = A (n - 1) sqrt(1 + c^2) d I on a ridge inside the arm
    amplitude = turn / ((arm.n_links - 1) * norm * d * _ridge_integral())
    centre = np.array([0.5, s_track0 + 0.5 * c])
    rest = arm.rest
    theta_std = OUTPUT_STD_FRACTION * max(abs(amplitude), 1e-6)
    dl_std = FLAT_STD * rest[DELTA_L]
    out_std = np.array([FLAT_STD, FLAT_STD, theta_std, dl_std])
    means, covs = [], []
    offset_d = BACKGROUND_OFFSET * d
    for offset, height in ((0.0, amplitude), (-offset_d, 0.0), (offset_d, 0.0)):
        mean = np.concatenate([centre + offset * across, rest])
        mean[2 + THETA_X] = height
        cov = np.zeros((6, 6))
        cov[:2, :2] = cov_in
        cov[2:, 2:] = np.diag(out_std**2)
        means.append(mean)
        covs.append(cov)
    gmm = GMM.from_parameters(np.full(3, 1.0 / 3.0), np.array(means), np.array(covs))
    design = {
        "speed_m_per_s": speed,
        "turn_rad": turn,
        "width_m": width,
        "start_m": start,
        "index_speed": c,
        "lead_tau": tau,
        "amplitude_rad_per_link": amplitude,
        "cross_track_std": d,
    }
    return Primitive("bend", arm, gmm, kp, kv, design)


def elongation(
    arm: Arm,
    *,
    extension: float,
    proximal_length: float | None = None,
    kp: float = KP,
    kv: float | None = None,
) -> Primitive:
    """The proximal ``proximal_length`` m of the arm (default: half) lengthens by
    ``extension`` m over the movement, the distal part keeps its length."""
    extension = _finite("extension", extension, "m")
    kp, kv = _gains(kp, kv)
    proximal_length = 0.5 * arm.length if proximal_length is None else proximal_length
    proximal_length = _finite("proximal_length", proximal_length, "m", positive=True)
    if proximal_length >= arm.length:
        raise ValueError(
            f"proximal_length={proximal_length} m; must be shorter than the arm's {arm.length} m"
        )
    tau = kv / kp
    split = arm.index_from_arc(proximal_length)
    t_centre = 0.5 - tau
    cov = np.diag([TIME_STD**2, SPLIT_STD**2, 0.0, 0.0, 0.0, 0.0])
    # responsibilities of the proximal-end Gaussian: logistic(t) x logistic(s)
    h_t1 = 1.0 / (1.0 + math.exp(-(1.0 - t_centre) * 1.0 / TIME_STD**2))
    h_s = 1.0 / (1.0 + np.exp((arm.s - split) * 2.0 * SPLIT_OFFSET / SPLIT_STD**2))
    per_link = extension / (h_t1 * float(h_s.sum()))  # e: the translation along Delta L
    rest = arm.rest
    dl_std = OUTPUT_STD_FRACTION * max(abs(per_link), FLAT_STD * rest[DELTA_L])
    cov[2:, 2:] = np.diag([FLAT_STD**2] * 3 + [dl_std**2])
    means = []
    for t_mean in (t_centre - 0.5, t_centre + 0.5):
        for s_mean in (split - SPLIT_OFFSET, split + SPLIT_OFFSET):
            mean = np.concatenate([[t_mean, s_mean], rest])
            if t_mean > t_centre and s_mean < split:
                mean[2 + DELTA_L] += per_link  # the one Gaussian translated in elongation
            means.append(mean)
    gmm = GMM.from_parameters(np.full(4, 0.25), np.array(means), np.array([cov] * 4))
    design = {
        "extension_m": extension,
        "proximal_length_m": proximal_length,
        "lead_tau": tau,
        "translation_m_per_link": per_link,
        "split_index": split,
    }
    return Primitive("elongation", arm, gmm, kp, kv, design)


def combine(primitives, weights, *, name: str = "combination") -> Combination:
    """The weighted combination (module docstring) of primitives on one arm with one pair
    of gains; ``weights`` finite, >= 0 and not all zero, one per primitive."""
    primitives = tuple(primitives)
    weights = tuple(float(w) for w in np.asarray(weights, dtype=float).ravel())
    if not primitives:
        raise ValueError("combine needs at least one primitive")
    if len(weights) != len(primitives):
        raise ValueError(f"{len(weights)} weights for {len(primitives)} primitives")
    if not all(np.isfinite(w) and w >= 0 for w in weights) or not any(weights):
        raise ValueError(f"weights={list(weights)}; must be finite, >= 0 and not all zero")
    first = primitives[0]
    for other in primitives[1:]:
        if other.arm != first.arm or (other.kp, other.kv) != (first.kp, first.kv):
            raise ValueError("combined primitives must share the arm and the gains kP, kV")
    return Combination(name, primitives, weights)


# ----------------------------------------------------------------------------- measurements


def arc_positions(x: np.ndarray) -> np.ndarray:
    """Arc position (m) of each link's centre (n_t, n_links) of surfaces x (n_t, n_links, 4)."""
    lengths = np.asarray(x, dtype=float)[..., DELTA_L]
    return np.cumsum(lengths, axis=-1) - 0.5 * lengths


def bend_peak(x: np.ndarray) -> np.ndarray:
    """Arc position (m, n_t) of the bend's peak: the link of largest |theta_x|, refined by a
    parabola through it and its neighbours, mapped through ``arc_positions``."""
    x = np.asarray(x, dtype=float)
    bend = np.abs(x[..., THETA_X])
    n = bend.shape[-1]
    j = np.clip(np.argmax(bend, axis=-1), 1, n - 2)
    rows = np.arange(bend.shape[0])
    left, mid, right = bend[rows, j - 1], bend[rows, j], bend[rows, j + 1]
    curv = left - 2.0 * mid + right
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(curv < 0, 0.5 * (left - right) / curv, 0.0)
    index = j + np.clip(shift, -0.5, 0.5)
    arcs = arc_positions(x)
    return np.array([np.interp(i, np.arange(n), a) for i, a in zip(index, arcs, strict=True)])


def peak_speed(times: np.ndarray, peak: np.ndarray, window: tuple[float, float]) -> float:
    """Least-squares slope (m/s) of ``peak`` (m) against ``times`` (s) inside ``window``
    (a fraction of the span, e.g. (0.3, 0.8))."""
    times, peak = np.asarray(times, dtype=float), np.asarray(peak, dtype=float)
    span = times[-1] - times[0]
    inside = (times >= times[0] + window[0] * span) & (times <= times[0] + window[1] * span)
    if inside.sum() < 2:
        raise ValueError(f"window {window} holds fewer than 2 samples")
    return float(np.polyfit(times[inside], peak[inside], 1)[0])

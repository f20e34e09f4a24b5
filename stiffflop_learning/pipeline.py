"""The paper's octopus-imitation experiment as data: demonstration, policy, goal (pure numpy).

Implements "Imitation of octopus motion by the STIFF-FLOP robot" of Malekzadeh, Calinon et al.
(2014) up to the robot: everything here is numpy/scipy (no mujoco); the rollouts that measure a
policy on the robot live in ``stiffflop_learning.experiment``.  The robot enters only as
``RobotLimits`` (module count, rest length, workspace limits), which the experiment fills from
``stiffflop_sim.params``: this module states no robot numbers of its own.

Chain (``build_demonstration``)
-------------------------------
1. A raw arm recording (T, N, 3) m: a built-in motion (``BUILTIN_MOTIONS``: the synthetic
   ``octopus.generate_reach``) or the user's own (``octopus.load_recording``) ->
   ``scale_recording``: ``octopus.preprocess(n_s=50, n_t=51, degree=7, robot_length)`` (the
   experiment's 0.118 m for two modules, ``stiffflop_learning.experiment.config``) and
   ``octopus.check_backbone``: smoothed, robot-scaled backbone ``points`` (n_t, n_s, 3) m, base
   at 0.  n_t = 51 puts the goal times t = 0.2, 0.5, 1 on grid nodes (10, 25, 50).
2. ``surfaces.to_surfaces`` -> x (n_t, n_links, 4) = [theta_z, theta_y, theta_x, Delta L]
   (rad, rad, rad, m) on the grids t = linspace(0, 1, n_t), s = linspace(0, 1, n_links).
3. DS-GMR (eqs. 1-4) with K = 3 Gaussians over xi = [t, s, y], fitted to the *scaled* surfaces
   x / c, c (4,) the per-channel scale that gives every channel a standard deviation of
   ``CHANNEL_STD`` = 3 over the demonstration.  Why scale: the GMM adds reg = 1e-4 I to every
   covariance (PbDlib), while the raw channels have variances 1e-7 (Delta L, m^2) to 1.5e-3
   (theta_x per link, rad^2), so unscaled the regulariser swamps them.  Std 3 (10x the inputs'
   0.29) lets EM split along the surfaces' shape rather than the inputs, and is the least
   seed-sensitive choice (figures: ``docs/learning.md``).
4. Gains: kP = 400 (natural frequency 20 per movement), kV = 2 sqrt(kP) (the paper's critical
   damping); PbDlib's 100 is seed-sensitive on this reach, 400 is not (``docs/learning.md``).
5. ``policy.policy_from_gmm`` -> theta (36,) = [mu_k, u_k] per component (the paper's policy:
   centres and first eigencomponents), with the template holding the rest.

Policy -> robot (``policy_to_cc``)
----------------------------------
theta -> ``gmm_from_policy`` -> ``DSGMR.from_gmm(kP, kV).reproduce(t, s)`` (eq. 4, x0 = the
GMR attractor at t = 0) -> unscale -> ``retarget.to_modules(clip=True)`` -> cc (n_t, K, 3) rows
[L, alpha, beta] with the paper's hard limits L0 <= L <= 1.8 L0, beta <= 2 pi / 3 applied to every
policy tried.  A policy whose reproduction is not finite raises ``DecodingError`` (the evaluators
record it as a failed rollout).

Goal
----
The octopus goal is the tip of the smoothed, robot-scaled demonstration at t = 0.2, 0.5, 1,
stacked into 9-D (m, base frame): zeta^I* of the regression.

Reproduction error
------------------
``reproduction_error``: RMS over t of |tip(DS-GMR reproduction) - tip(demonstration)|, the
reproduced surfaces turned back into a backbone by ``surfaces.from_surfaces``, in % of the arm
length at t = 0.  The reproduction figure uses enough Gaussians to follow the travelling bend
(``REPRODUCTION_COMPONENTS``, best of ``REPRODUCTION_RESTARTS`` EM restarts); the 3-Gaussian
model behind the paper's 36-D policy (``policy_reproduction_error``) is coarser, since three
local-linear GMR pieces over (t, s) cannot follow the bend, and self-refinement starts from it.
Figures: ``docs/learning.md``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from stiffflop_learning import octopus, retarget, surfaces
from stiffflop_learning.dsgmr import DSGMR, attractor_surfaces, critical_damping
from stiffflop_learning.policy import PolicyTemplate, gmm_from_policy, policy_from_gmm

__all__ = [
    "CHANNEL_STD",
    "DecodingError",
    "GOAL_TIMES",
    "KP",
    "N_COMPONENTS",
    "Demonstration",
    "PolicyDecoder",
    "RobotLimits",
    "BUILTIN_MOTIONS",
    "build_demonstration",
    "retarget_to_robot",
    "goal_distances",
    "goal_from_tip_path",
    "policy_to_cc",
    "policy_reproduction_error",
    "reproduction_error",
    "scale_recording",
    "scaled_reach",
]

GOAL_TIMES = (0.2, 0.5, 1.0)  # paper: the reward compares the tips at t = 0.2, 0.5 and 1
N_T = 51  # time samples: 0.2, 0.5, 1 fall on nodes 10, 25, 50
N_S = 50  # backbone points per frame (paper: 50 x 50 after pre-processing)
SMOOTHING_DEGREE = 7  # paper: 2-D polynomial of degree 7
N_COMPONENTS = 3  # paper: three Gaussians, a 36-D policy
# The reproduction figure: the encoding itself, with enough Gaussians for the travelling
# bend; 24 with 8 restarts is the smallest that meets 2 % RMS (docs/learning.md).
REPRODUCTION_COMPONENTS = 24
REPRODUCTION_RESTARTS = 8
KP = 400.0  # DS stiffness per unit movement time (see module docstring, point 4)
CHANNEL_STD = 3.0  # std of every scaled surface channel (module docstring, point 3)
# The least spread a surface channel is scaled by: 1 urad for the angles, below anything a
# recording resolves, and 25 um for Delta L, 1 % of a link of the 0.118 m arm (2.4 mm).  A
# channel that does not vary (a motion in one plane has theta_x = theta_z = 0 throughout; an
# arm that does not stretch, Delta L constant) is held constant by the model rather than divided
# by its round-off or its jitter.  The Delta L floor was 1 nm until the recordings study
# (docs/recordings_study.md): an arm that does not stretch still shows 0.6-10 um of Delta L
# spread from the smoothing, which that scaling blew up to the size of the real channels, so
# the GMM spent its fit on the jitter and the search explored Delta L by under 1 um (planar
# bend, kinematic, 6 runs: 0.81 -> 0.06 mm with the floor).  The octopus reach's Delta L
# varies by 335 um, above the floor, so its figures do not change.
CHANNEL_STD_FLOOR = np.array([1e-6, 1e-6, 1e-6, 25e-6])  # rad, rad, rad, m
GMM_SEED = 0  # k-means++ seed of the demonstration's GMM
# Built-in motions by name: raw recordings (T, N, 3) m.  The octopus reach is the only one so far
# (the paper's experiment); a user's recording is given as a file instead.
BUILTIN_MOTIONS = {"octopus": octopus.generate_reach}


class DecodingError(ValueError):
    """A policy whose DS-GMR reproduction is not finite: it decodes to no robot target."""


@dataclasses.dataclass(frozen=True)
class RobotLimits:
    """The robot the movement is retargeted to: K modules of rest length L0 (m), each limited
    to L0 <= L <= (1 + max_elongation) L0 and beta <= max_beta (rad).  Given by the caller
    (``stiffflop_learning.experiment.task.robot_limits`` reads ``stiffflop_sim.params``)."""

    n_modules: int
    rest_length: float
    max_elongation: float
    max_beta: float

    def __post_init__(self):
        if isinstance(self.n_modules, bool) or not isinstance(self.n_modules, int | np.integer):
            raise ValueError(f"n_modules={self.n_modules!r}; must be an integer >= 1")
        if self.n_modules < 1:
            raise ValueError(f"n_modules={self.n_modules}; must be an integer >= 1")
        if not (np.isfinite(self.rest_length) and self.rest_length > 0):
            raise ValueError(f"rest_length={self.rest_length} m; must be finite and > 0")
        if not (np.isfinite(self.max_elongation) and self.max_elongation >= 0):
            raise ValueError(f"max_elongation={self.max_elongation}; must be finite and >= 0")
        if not (np.isfinite(self.max_beta) and 0 < self.max_beta <= np.pi):
            raise ValueError(f"max_beta={self.max_beta} rad; must lie in (0, pi]")

    def clip_options(self) -> dict:
        """The keywords of ``retarget.to_modules(..., clip=True)`` for this robot."""
        return {
            "rest_length": self.rest_length,
            "max_elongation": self.max_elongation,
            "max_beta": self.max_beta,
            "clip": True,
        }


@dataclasses.dataclass(frozen=True)
class PolicyDecoder:
    """Everything that maps a policy vector theta to robot module variables (picklable).

    template: GMM parts the policy does not hold; t (n_t,), s (n_links,): grids;
    channel_scale (4,): x_scaled = x / channel_scale; kp, kv: DS gains; robot: the limits.
    """

    template: PolicyTemplate
    t: np.ndarray
    s: np.ndarray
    channel_scale: np.ndarray
    kp: float
    kv: float
    robot: RobotLimits

    @property
    def n_modules(self) -> int:
        return self.robot.n_modules

    @property
    def policy_dim(self) -> int:
        return self.template.policy_dim

    def surfaces(self, theta: np.ndarray) -> np.ndarray:
        """Reproduced surfaces x (n_t, n_links, 4) [theta_z, theta_y, theta_x, Delta L] (rad, m)."""
        model = DSGMR.from_gmm(gmm_from_policy(theta, self.template), kp=self.kp, kv=self.kv)
        x = model.reproduce(self.t, self.s) * self.channel_scale  # eq. (4), then unscale
        if not np.all(np.isfinite(x)):
            raise DecodingError("the DS-GMR reproduction of this policy is not finite")
        return x

    def cc(self, theta: np.ndarray) -> np.ndarray:
        """Module variables cc (n_t, K, 3) [L, alpha, beta], clipped to the hard limits."""
        x = self.surfaces(theta)
        offsets = np.maximum(x[..., 3], 0.0)  # a link length cannot be negative
        return retarget_to_robot(x[..., :3], offsets, self.robot)


@dataclasses.dataclass(frozen=True)
class Demonstration:
    """The octopus demonstration and its DS-GMR encoding (see the module docstring).

    points (n_t, n_s, 3) m: smoothed robot-scaled backbone; x (n_t, n_links, 4): its surfaces;
    policy (36,): theta of the fitted GMM (its size depends on the Gaussians, not on the
    module count K: the GMM encodes the surfaces over the arm index, which are retargeted to
    K modules only when decoded); goal (9,) m: octopus tips at GOAL_TIMES;
    natural_scale (36,): the spread of the GMM data in each policy dimension (the std of
    xi = [t, s, y] along that dimension, for centres and main axes alike);
    cc_retargeted (n_t, K, 3): the demonstration retargeted directly (no DS-GMR).
    """

    points: np.ndarray
    x: np.ndarray
    decoder: PolicyDecoder
    policy: np.ndarray
    goal: np.ndarray
    natural_scale: np.ndarray
    cc_retargeted: np.ndarray

    @property
    def t(self) -> np.ndarray:
        return self.decoder.t

    @property
    def arm_length(self) -> float:
        """Arm length at t = 0 (m)."""
        return float(np.sum(np.linalg.norm(np.diff(self.points[0], axis=0), axis=-1)))

    @property
    def tip_path(self) -> np.ndarray:
        """Octopus tip (n_t, 3) m."""
        return self.points[:, -1]


def goal_from_tip_path(tip_path: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Goal (9,) = tips at GOAL_TIMES stacked, from a tip path (n, 3) sampled at t (n,)."""
    tip_path = np.asarray(tip_path, dtype=float)
    t = np.asarray(t, dtype=float)
    if tip_path.ndim != 2 or tip_path.shape != (t.size, 3):
        raise ValueError(f"tip_path must be ({t.size}, 3) to match t; got {tip_path.shape}")
    tips = np.stack([np.interp(GOAL_TIMES, t, tip_path[:, i]) for i in range(3)], axis=-1)
    return tips.ravel()


def goal_distances(goal: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """|x_r(t) - x_o(t)| (3,) m at the three goal times, from two 9-D goals."""
    diff = np.asarray(goal, dtype=float).reshape(-1, 3) - np.asarray(desired).reshape(-1, 3)
    return np.linalg.norm(diff, axis=-1)


def retarget_to_robot(angles: np.ndarray, offsets: np.ndarray, robot: RobotLimits) -> np.ndarray:
    """``retarget.to_modules`` to ``robot``'s modules, clipped to its hard limits."""
    return retarget.to_modules(angles, offsets, robot.n_modules, **robot.clip_options())


def policy_to_cc(theta: np.ndarray, demo: Demonstration | PolicyDecoder) -> np.ndarray:
    """Policy vector (36,) -> cc (n_t, K, 3) [L, alpha, beta] within the hard limits.

    Deterministic.
    """
    decoder = demo.decoder if isinstance(demo, Demonstration) else demo
    return decoder.cc(np.asarray(theta, dtype=float))


def scale_recording(raw: np.ndarray, robot_length: float) -> np.ndarray:
    """A raw recording (T, N, 3) m pre-processed and scaled to ``robot_length`` m at t = 0:
    (N_T, N_S, 3) m.  Raises ValueError for a recording the chain cannot encode: too few
    frames or points for the degree-7 fit, non-finite values, an arm of zero length
    (``octopus.check_arm_length``), or a backbone that folds back (``octopus.check_backbone``).
    """
    raw = octopus.check_arm_length(
        raw, min_frames=SMOOTHING_DEGREE + 1, min_points=SMOOTHING_DEGREE + 1
    )
    points = octopus.preprocess(
        raw, n_s=N_S, n_t=N_T, degree=SMOOTHING_DEGREE, robot_length=robot_length
    )
    return octopus.check_backbone(points)


def scaled_reach(robot_length: float) -> np.ndarray:
    """The built-in octopus reach, pre-processed and scaled: ``scale_recording``."""
    return scale_recording(octopus.generate_reach(), robot_length)


def build_demonstration(
    robot: RobotLimits,
    *,
    robot_length: float,
    n_components: int = N_COMPONENTS,
    kp: float = KP,
    channel_std: float = CHANNEL_STD,
    gmm_seed: int = GMM_SEED,
    raw: np.ndarray | None = None,
) -> Demonstration:
    """Pre-process and encode a recording (module docstring, points 1-5), scaled to
    ``robot_length`` m at t = 0, for the robot ``robot``.  ``raw`` (T, N, 3) m: the recording
    (default: the built-in octopus reach)."""
    raw = octopus.generate_reach() if raw is None else raw
    points = scale_recording(raw, robot_length)
    angles, offsets = surfaces.to_surfaces(points)
    x = np.concatenate([angles, offsets[..., None]], axis=-1)  # [theta_z, theta_y, theta_x, dL]
    t = np.linspace(0.0, 1.0, x.shape[0])
    s = np.linspace(0.0, 1.0, x.shape[1])
    channel_scale = np.maximum(x.reshape(-1, 4).std(axis=0), CHANNEL_STD_FLOOR) / channel_std
    kv = critical_damping(kp)  # the paper: critical damping
    model = DSGMR(n_components, kp=kp, kv=kv, seed=gmm_seed).fit(t, s, x / channel_scale)
    theta, template = policy_from_gmm(model.gmm)
    decoder = PolicyDecoder(
        template=template,
        t=t,
        s=s,
        channel_scale=channel_scale,
        kp=float(kp),
        kv=float(kv),
        robot=robot,
    )
    # spread of the GMM data xi = [t, s, y] per dimension (y: the fitted attractor surfaces)
    y = attractor_surfaces(x / channel_scale, t, kp, kv).reshape(-1, 4)
    grid_t, grid_s = np.meshgrid(t, s, indexing="ij")
    # a channel held constant (``CHANNEL_STD_FLOOR``) is explored by its floor: 1 urad or 25 um
    y_std = np.maximum(y.std(axis=0), CHANNEL_STD_FLOOR / channel_scale)
    xi_std = np.concatenate([[grid_t.std(), grid_s.std()], y_std])
    natural_scale = np.tile(np.concatenate([xi_std, xi_std]), n_components)  # [mu_k, u_k] * K
    cc_retargeted = retarget_to_robot(angles, offsets, robot)
    return Demonstration(
        points=points,
        x=x,
        decoder=decoder,
        policy=theta,
        goal=goal_from_tip_path(points[:, -1], t),
        natural_scale=natural_scale,
        cc_retargeted=cc_retargeted,
    )


def _tip_error(demo: Demonstration, x: np.ndarray) -> dict:
    points = surfaces.from_surfaces(x[..., :3], x[..., 3])
    error = np.linalg.norm(points[:, -1] - demo.tip_path, axis=-1)  # (n_t,)
    rms, worst = float(np.sqrt(np.mean(error**2))), float(error.max())
    return {
        "rms_m": rms,
        "max_m": worst,
        "rms_percent": 100.0 * rms / demo.arm_length,
        "max_percent": 100.0 * worst / demo.arm_length,
        "arm_length_m": demo.arm_length,
    }


def policy_reproduction_error(demo: Demonstration) -> dict:
    """Tip error of the 3-Gaussian model behind the 36-D policy (the imitation's start).

    Returns {"rms_m", "max_m", "rms_percent", "max_percent", "arm_length_m"}; percentages of
    the arm length at t = 0.
    """
    return _tip_error(demo, demo.decoder.surfaces(demo.policy))


def reproduction_error(
    demo: Demonstration,
    *,
    n_components: int = REPRODUCTION_COMPONENTS,
    n_init: int = REPRODUCTION_RESTARTS,
) -> dict:
    """DS-GMR reproduction vs the demonstration: tip error over t (module docstring).

    The encoding as such, with enough Gaussians to follow the travelling bend
    (``n_components``, best of ``n_init`` EM restarts), reproduced by double
    integration and mapped back to Cartesian. Returns {"rms_m", "max_m",
    "rms_percent", "max_percent", "arm_length_m", "n_components", "n_init",
    "policy_model"}, the last being ``policy_reproduction_error`` of the 3-Gaussian
    model that the 36-D policy encodes.
    """
    dec = demo.decoder
    model = DSGMR(int(n_components), kp=dec.kp, kv=dec.kv, n_init=int(n_init), seed=GMM_SEED)
    model.fit(dec.t, dec.s, demo.x / dec.channel_scale)
    out = _tip_error(demo, model.reproduce(dec.t, dec.s) * dec.channel_scale)
    out.update(n_components=int(n_components), n_init=int(n_init))
    out["policy_model"] = policy_reproduction_error(demo)
    return out

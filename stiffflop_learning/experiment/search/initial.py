"""The covariance of the initial random policies: spread along the directions that move the goal.

RWR starts from the demonstration and ``n_initial - 1`` random policies around it; its first
regression step, eq. (5) conditioned on g*, can only move the policy within the span of those
draws.  Drawn isotropically, the paper's 19 draws span 19 of the policy's 36 dimensions at
random, while the goal (three tips, 9-D) depends at first order on only 9 directions: the row
space of the goal's Jacobian J (9 x 36).  The first steps then miss by several mm and the trust
region shortens them (docs/figure13.md, "What stood in the way").

``initial_shape = "goal"`` puts the initial variance into those 9 directions:

    Sigma_z = w P + OFF_GOAL_STD^2 (I - P),    P = V V^T,

in each policy dimension's natural-scale units (z = (theta - theta_demo) / natural_scale, as
everywhere in the search), with V (36, 9) the right singular vectors of J at the
demonstration's policy, and w chosen so that the total variance, trace(Sigma_z), is the
isotropic spread's 36: the same amount of exploration, in other directions.  The covariance in
theta is ``initial_spread^2 * S Sigma_z S``, S = diag(natural_scale).  ``"isotropic"`` is the
paper's plain draw, ``initial_spread^2 * S^2``.

J is the constant-curvature kinematic model's (``KinematicEvaluator``: the decoder's targets
through CC kinematics), by forward differences of ``JACOBIAN_STEP`` natural-scale units: 37
model evaluations (about 0.2 s), no rollout, with one BLAS thread (as ``task.demonstration``):
the covariance must be the same to the bit in every process, or a resumed run would draw
other policies than the run it continues.  On the physics evaluator that model is the
controller's own, and its directions are a prior; on the kinematic evaluator it is the
evaluator itself, so there the shaping uses 37 model evaluations that the rollout count does
not include.  What it changed, measured: docs/figure13.md.
"""

from __future__ import annotations

import numpy as np
from threadpoolctl import threadpool_limits

from stiffflop_learning import pipeline
from stiffflop_learning.experiment.config import INITIAL_SHAPES, ExperimentConfig

__all__ = ["INITIAL_SHAPES", "JACOBIAN_STEP", "OFF_GOAL_STD", "goal_jacobian", "initial_covariance"]

# std of the directions the goal does not depend on at first order, relative to the isotropic
# spread: a modelling choice (docs/figure13.md, "How much spread off the goal's directions").
# Not 0: the map is not linear, and the other directions matter at second order.  Physics, 4
# runs per recording: the turning-plane recording 0.50 mm at 0.1 (one run of four stalled at
# 1.39), 0.21 at 0.3, 0.25 at 0.5; the octopus's 30 runs 0.14 mm at 0.1 and 0.3.
OFF_GOAL_STD = 0.3
JACOBIAN_STEP = 1e-4  # natural-scale units: the map is smooth (scripts/figure13.py uses it too)
_CACHE: dict = {}
_CACHE_SIZE = 4


def goal_jacobian(demo: pipeline.Demonstration) -> np.ndarray:
    """d goal / d z (G, P) at the demonstration's policy, on CC kinematics, z in natural-scale
    units (module docstring)."""
    from stiffflop_learning.experiment.rollouts.evaluators import KinematicEvaluator
    from stiffflop_learning.experiment.rollouts.kinematic_stack import evaluate_policies

    n = demo.policy.size
    steps = np.vstack([np.zeros(n), JACOBIAN_STEP * np.eye(n)])
    evaluator = KinematicEvaluator(demo.goal, ExperimentConfig(evaluator="kinematic"))
    rollouts = evaluate_policies(demo.policy + steps * demo.natural_scale, demo.decoder, evaluator)
    if not all(r.ok for r in rollouts):
        bad = next(r.message for r in rollouts if not r.ok)
        raise ValueError(f"the goal's Jacobian at the demonstration failed to evaluate: {bad}")
    goals = np.array([r.goal for r in rollouts])
    return (goals[1:] - goals[0]).T / JACOBIAN_STEP


def goal_directions(jacobian: np.ndarray) -> np.ndarray:
    """(P, k): an orthonormal basis of the Jacobian's row space, k its numerical rank (at most
    G; directions with a singular value below 1e-9 of the largest are left out)."""
    _, singular, vt = np.linalg.svd(jacobian, full_matrices=False)
    rank = int(np.sum(singular > 1e-9 * singular[0])) if singular.size and singular[0] > 0 else 0
    return vt[:rank].T


def initial_covariance(demo: pipeline.Demonstration, config: ExperimentConfig) -> np.ndarray:
    """The initial random policies' covariance (P, P) in theta, for ``config.initial_shape``
    (module docstring).  Computed once per demonstration and setting."""
    shape, spread = config.initial_shape, config.initial_spread
    scale = demo.natural_scale
    if shape == "isotropic":
        return np.diag((spread * scale) ** 2)
    if shape != "goal":
        raise ValueError(f"initial_shape={shape!r}; allowed: {', '.join(INITIAL_SHAPES)}")
    decoder = demo.decoder  # what the Jacobian depends on: the policy and its decoding
    key = (
        demo.policy.tobytes(),
        scale.tobytes(),
        decoder.t.tobytes(),
        decoder.s.tobytes(),
        decoder.channel_scale.tobytes(),
        (decoder.kp, decoder.kv, repr(decoder.robot)),
        spread,
    )
    if key not in _CACHE:
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        with threadpool_limits(1):  # the same bits in every process, whatever BLAS's threads
            _CACHE[key] = _goal_shaped(goal_directions(goal_jacobian(demo)), scale, spread)
    return _CACHE[key].copy()


def _goal_shaped(directions: np.ndarray, scale: np.ndarray, spread: float) -> np.ndarray:
    n, k = directions.shape
    projector = directions @ directions.T
    off = OFF_GOAL_STD**2
    weight = (n - off * (n - k)) / k if k else off  # trace(Sigma_z) = n, as isotropic
    sigma_z = weight * projector + off * (np.eye(n) - projector)
    cov = spread**2 * (scale[:, None] * sigma_z * scale[None, :])
    return 0.5 * (cov + cov.T)  # symmetric to the bit, as RWRSettings keeps it

"""Eq. (5) of Malekzadeh, Calinon et al. 2014 and its conditioning: the maths of
``stiffflop_learning.rwr``.

Notation
--------
p        policy parameters, (P,) (for the octopus task: the 36-D GMM policy vector).
g        achieved goal, (G,) (the paper: three 3-D tip positions, G = 9).
g*       desired goal (the regression input zeta^I*).
zeta     augmented sample [g; p], (G + P,).
r        scalar reward of a sample, >= 0 (exponential form, see reward_from_distances).
M        number of best samples kept ("importance sampling").
Sigma0   minimal exploration noise, block-diagonal diag(Sigma0_goal, Sigma0_policy).

``RWRSearch.ask`` sorts all samples told so far by reward, keeps the best M and fits (eq. 5)
  mu    = sum_m r_m zeta_m / sum_m r_m
  Sigma = sum_m r_m (zeta_m - mu)(zeta_m - mu)^T / sum_m r_m + Sigma0
then conditions N(mu, Sigma) on g = g* (GMR with one component, eq. 3):
  mean_p = mu_p + Sigma_pg (Sigma_gg)^+ (g* - mu_g)
  cov_p  = Sigma_pp - Sigma_pg (Sigma_gg)^+ Sigma_gp
and draws the next policy from N(mean_p, cov_p).  The paper's eq. (5) centres Sigma on the new
mean (PbDlib's demo_search01 on the previous one); these functions follow the paper.

Goal block.  With M samples the weighted Sigma_gg has rank <= M - 1, singular whenever G >= M.
Sigma0_goal (default 0) is added to it and it is inverted with a symmetric pseudo-inverse (relative
eigenvalue cutoff 1e-10), so the regression only uses goal directions that the kept samples span.
cov_p >= Sigma0_policy always (Schur complements are monotone), so exploration never falls below the
minimal noise.  A goal-block ridge Sigma0_goal > 0 damps every direction whose goal spread is below
it.  A ridge near the spread of the goals that matter slows the search (measured on
``stiffflop_learning.rwr``'s synthetic problem: 0.03 std gives a median of 5 iterations instead of
3; 0.1 std fails 59/200 runs), hence the default 0 here.  A ridge far below it is what the physics
needs: a goal component that the policies barely move (the out-of-plane tip of a planar bend: a
few um of spread, from the arm's asymmetries, and 30 um off the goal) is otherwise spanned, and
counts tens of its std in the trust region's Mahalanobis length, which then shortens the step in
every direction.  The experiment's ridge is 10 um (``ExperimentConfig.rwr_goal_ridge``; the
measurements: docs/recordings_study.md).

The search that uses these (ask/tell, the kept set, step size, trust region, checkpoints) is
``stiffflop_learning.rwr.RWRSearch``, which imports them from here.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "PBDLIB_N_BEST",
    "PINV_RCOND",
    "as_covariance",
    "condition_on_goal",
    "default_n_best",
    "joint_gaussian",
    "reward_from_distances",
]

PBDLIB_N_BEST = 5  # PbDlib demo_search01: keep the best 5 after sorting
PINV_RCOND = 1e-10  # relative eigenvalue cutoff of the goal-block pseudo-inverse


def default_n_best(goal_dim: int) -> int:
    """M = max(5, 2 G): PbDlib's 5, raised so the regression on G goal dims is overdetermined."""
    return max(PBDLIB_N_BEST, 2 * goal_dim)


def reward_from_distances(distances: np.ndarray, delta: float) -> np.ndarray:
    """r = mean over points of exp(-delta d): the paper's r = 1/3 sum_t exp(-delta |x_r - x_o|).

    distances (..., n_points) >= 0; returns (...).
    """
    distances = np.asarray(distances, dtype=float)
    if distances.ndim == 0 or distances.shape[-1] == 0:
        raise ValueError(
            f"distances must be (..., n_points) with n_points >= 1; got {distances.shape}"
        )
    if not (np.all(np.isfinite(distances)) and np.all(distances >= 0.0)):
        raise ValueError("distances must be finite and >= 0")
    if not (np.isfinite(delta) and delta > 0.0):
        raise ValueError(f"delta={delta!r}; the bandwidth must be finite and > 0")
    return np.mean(np.exp(-delta * distances), axis=-1)  # 1/n sum exp(-delta d)


def as_covariance(value, size: int, name: str, allow_zero: bool = False) -> np.ndarray:
    """Scalar or (size,) = standard deviations, (size, size) = covariance."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim <= 1:
        std = np.broadcast_to(arr, (size,)) if arr.ndim == 0 else arr
        if std.shape != (size,):
            raise ValueError(
                f"{name} must be a scalar, ({size},) or ({size}, {size}); got {arr.shape}"
            )
        if (
            not np.all(np.isfinite(std))
            or np.any(std < 0.0)
            or (not allow_zero and np.any(std == 0.0))
        ):
            bound = ">= 0" if allow_zero else "> 0"
            raise ValueError(f"{name} standard deviations must be finite and {bound}")
        return np.diag(std**2)
    if arr.shape != (size, size):
        raise ValueError(f"{name} must be a scalar, ({size},) or ({size}, {size}); got {arr.shape}")
    if not np.all(np.isfinite(arr)) or not np.allclose(arr, arr.T):
        raise ValueError(f"{name} covariance must be finite and symmetric")
    eigmin = float(np.linalg.eigvalsh(arr)[0])
    if eigmin < 0.0 or (not allow_zero and eigmin <= 0.0):
        kind = "positive semi-definite" if allow_zero else "positive-definite"
        raise ValueError(f"{name} covariance must be {kind}; smallest eigenvalue {eigmin:.3g}")
    return 0.5 * (arr + arr.T)


def joint_gaussian(
    goals: np.ndarray,
    policies: np.ndarray,
    rewards: np.ndarray,
    *,
    n_best: int,
    sigma0_goal: np.ndarray,
    sigma0_policy: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (5): the reward-weighted Gaussian of zeta = [g; p] over the best ``n_best`` samples.

    goals (n, G), policies (n, P), rewards (n,) >= 0; sigma0_goal (G, G) and sigma0_policy
    (P, P) are added to the diagonal blocks.  Ties in reward keep the earlier sample.  All
    kept rewards zero: the kept samples are weighed equally.  Returns mu (G + P,), Sigma.
    """
    order = np.argsort(-rewards, kind="stable")[:n_best]  # best M by reward
    weights = rewards[order]
    if weights.sum() <= 0.0:  # all kept rewards zero: weigh them equally
        weights = np.ones_like(weights)
    zeta = np.hstack([goals[order], policies[order]])  # zeta = [g; p]
    mu = weights @ zeta / weights.sum()  # mu = sum r zeta / sum r
    dev = zeta - mu
    n_goal = goals.shape[1]
    sigma = (weights[:, None] * dev).T @ dev / weights.sum()  # sum r (z-mu)(z-mu)^T / sum r
    sigma[:n_goal, :n_goal] += sigma0_goal  # + Sigma0 (goal block)
    sigma[n_goal:, n_goal:] += sigma0_policy  # + Sigma0 (policy block)
    return mu, sigma


def condition_on_goal(
    mu: np.ndarray,
    sigma: np.ndarray,
    goal: np.ndarray,
    *,
    max_step: float | None = None,
    direction_step: float | None = None,
    step_scale: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """N(mu, Sigma) of zeta = [g; p] conditioned on g = ``goal`` (G,): GMR with one component.

    mean = mu_p + s Sigma_pg Sigma_gg^+ (goal - mu_g), cov = Sigma_pp - Sigma_pg Sigma_gg^+
    Sigma_gp (the Schur complement), with the symmetric pseudo-inverse of the module docstring
    (the inverse where Sigma_gg is well conditioned).  ``direction_step``: the goal step's
    component along each principal direction of Sigma_gg shortened to at most that many of its
    std, and the directions the pseudo-inverse drops removed; then ``max_step``: the goal step
    shortened to at most that many std of Sigma_gg (Mahalanobis); ``step_scale`` s in (0, 1].
    """
    n_goal = np.asarray(goal).size
    s_gg = sigma[:n_goal, :n_goal]
    s_pg = sigma[n_goal:, :n_goal]
    s_pp = sigma[n_goal:, n_goal:]
    goal_step = goal - mu[:n_goal]
    if direction_step is None:  # numpy's: what the searches without the cap were measured with
        s_gg_pinv = np.linalg.pinv(s_gg, rcond=PINV_RCOND, hermitian=True)
    else:  # the pseudo-inverse from the principal directions that the cap works in
        values, directions = np.linalg.eigh(s_gg)
        kept = values > PINV_RCOND * values.max()
        inverse = np.where(kept, 1.0 / np.where(kept, values, 1.0), 0.0)
        s_gg_pinv = (directions * inverse) @ directions.T
        along = directions.T @ goal_step  # the step's components, in the goal's units
        in_std = np.abs(along) * np.sqrt(inverse)
        factor = np.minimum(1.0, direction_step / np.maximum(in_std, 1e-300))
        goal_step = directions @ (along * np.where(kept, factor, 0.0))
    gain = s_pg @ s_gg_pinv  # S_pg S_gg^+
    if max_step is not None:  # trust the linear regression only near its data
        length = float(np.sqrt(max(goal_step @ s_gg_pinv @ goal_step, 0.0)))
        if length > max_step:
            goal_step = goal_step * (max_step / length)
    step = gain @ goal_step  # Sigma_pg Sigma_gg^+ (g* - mu_g)
    mean = mu[n_goal:] + step_scale * step  # conditional mean, step scaled by s
    cov = s_pp - gain @ s_pg.T  # conditional covariance (Schur complement)
    return mean, 0.5 * (cov + cov.T)

"""Self-refinement by iterative reward-weighted regression (Malekzadeh, Calinon et al. 2014, eq. 5).

Notation
--------
p        policy parameters, (P,) (for the octopus task: the 36-D GMM policy vector).
g        achieved goal, (G,) (the paper: three 3-D tip positions, G = 9).
g*       desired goal (the regression input zeta^I*).
zeta     augmented sample [g; p], (G + P,).
r        scalar reward of a sample, >= 0 (exponential form, see reward_from_distances).
M        number of best samples kept ("importance sampling").
Sigma0   minimal exploration noise, block-diagonal diag(Sigma0_goal, Sigma0_policy).

Each ``ask`` sorts all samples told so far by reward, keeps the best M and fits (eq. 5)
  mu    = sum_m r_m zeta_m / sum_m r_m
  Sigma = sum_m r_m (zeta_m - mu)(zeta_m - mu)^T / sum_m r_m + Sigma0
then conditions N(mu, Sigma) on g = g* (GMR with one component, eq. 3):
  mean_p = mu_p + Sigma_pg (Sigma_gg)^+ (g* - mu_g)
  cov_p  = Sigma_pp - Sigma_pg (Sigma_gg)^+ Sigma_gp
and draws the next policy from N(mean_p, cov_p).  The paper's eq. (5) centres Sigma on the new
mean (PbDlib's demo_search01 on the previous one); this module follows the paper.

Goal block.  With M samples the weighted Sigma_gg has rank <= M - 1, singular whenever G >= M.
Sigma0_goal (default 0) is added to it and it is inverted with a symmetric pseudo-inverse
(relative eigenvalue cutoff 1e-10), so the regression only uses goal directions that the kept
samples span.  cov_p >= Sigma0_policy always (Schur complements are monotone), so exploration
never falls below the minimal noise.  A goal-block ridge Sigma0_goal > 0 damps every direction
whose goal spread is below it, which slows the search (measured below: 0.03 std gives a median of
5 iterations instead of 3; 0.1 std fails 59/200 runs), hence the default 0.

Measurements (goal = A p + b + 0.1 sin(p[:G]), r = mean_i exp(-3 |g_i - g*_i|), Sigma0_policy =
0.02^2 I, 20 initial policies from N(0, I), success = best r > 0.95 within 60 iterations):

M.  PbDlib keeps the best 5, which suits G <= 2.  The regression of p on g needs clearly more
samples than goal dims: P=6, G=3 (200 runs): M=5 fails 7, M=6 2, M=9 0; P=36, G=9 (the paper's
sizes, 30 runs): M=5 fails 29, M=10 12, M=18 0 (median 5 iterations).  Default M = max(5, 2 G).

Step size.  A regression step that lands far from the kept samples (extrapolation along a goal
direction the kept samples barely span, or nonlinearity) gives a poor sample that does not enter
the best M; the search distribution is then unchanged and the search can repeat the same poor
proposal forever (seen in 2/200 runs with M=6).  The step mu_p -> mean_p is therefore scaled by a
factor s in (0, 1], s = 1 at the start of the regression phase: a regression-phase sample that
misses the best M multiplies s by ``backtrack``, one that enters multiplies it by ``recovery``
(capped at 1).  The first rule alone (s back to 1 on every entry, as first written) made the
physics search alternate: the full step missed, the halved one entered, the full one missed
again.  With a recovery of backtrack**-0.5 the step settles where about 2 in 3 samples enter.
A sample *enters* when its reward is above the worst of the best M kept so far; while fewer than
M samples exist that is the worst of all of them (counting every early sample as an entry, as
first written, let poor regression steps repeat unchecked while the kept set filled up).
backtrack = recovery = 1 is the paper's plain algorithm.

Trust region (``max_step``, default None = off).  The goal step g* - mu_g can be shortened to at
most ``max_step`` standard deviations of the kept goals (Mahalanobis length under Sigma_gg^+),
so the linear regression is only followed near its data.  On the synthetic problem above it
slows the search (P=36, G=9, M=18, 30 runs: max_step 2 fails 13/30 and 3 fails 0/30 with a
median of 10 iterations against 7 unlimited), so the class leaves it off, the paper's plain
step.  On the physics experiment it is what keeps runs from stalling: the first regression
steps there extrapolate from 20 initial samples to a goal many of their std away, overshoot
by up to 40 mm, and those samples then steer the kept set; the experiment sets
``ExperimentConfig.rwr_max_step`` = 4 (measured in ``docs/experiment.md``).

Before ``n_initial`` samples have been told (the paper: 20 random policies), ``ask`` draws from
N(initial_policy, initial covariance) instead.  Hard limits: ``feasible`` (policy -> bool) makes
``ask`` redraw up to ``max_resample`` times, then ``constraint`` (policy -> projected policy) is
applied, so every policy returned satisfies both.

New goals (``RWRSearch.for_goal``).  The same samples serve another desired goal g': the
achieved goals are facts about the policies, only the rewards depend on g*.  ``for_goal``
rescores them for g', refits eq. (5) and conditions on g' (``joint_gaussian`` and
``condition_on_goal`` are the two steps as functions), so the policy for g' costs no rollout
and the search can go on from there.  A refined search's kept goals are clustered near the old
g*, so a g' several mm away lies many of their std outside them: a goal-block ridge
``sigma0_goal`` limits that extrapolation (``learning.experiment.new_goals``: measured).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

PBDLIB_N_BEST = 5  # PbDlib demo_search01: keep the best 5 after sorting
PINV_RCOND = 1e-10  # relative eigenvalue cutoff of the goal-block pseudo-inverse
DEFAULT_BACKTRACK = 0.5  # regression step factor on a miss (see module docstring)
DEFAULT_RECOVERY = DEFAULT_BACKTRACK**-0.5  # and on an entry, capped at a full step
DEFAULT_MAX_STEP = None  # longest goal step in std of the kept goals; None: no limit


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


def _as_covariance(value, size: int, name: str, allow_zero: bool = False) -> np.ndarray:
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
    step_scale: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """N(mu, Sigma) of zeta = [g; p] conditioned on g = ``goal`` (G,): GMR with one component.

    mean = mu_p + s Sigma_pg Sigma_gg^+ (goal - mu_g), cov = Sigma_pp - Sigma_pg Sigma_gg^+
    Sigma_gp (the Schur complement), with the symmetric pseudo-inverse of the module docstring
    (the inverse where Sigma_gg is well conditioned).  ``max_step``: the goal step shortened to
    at most that many std of Sigma_gg (Mahalanobis); ``step_scale`` s in (0, 1].
    """
    n_goal = np.asarray(goal).size
    s_gg = sigma[:n_goal, :n_goal]
    s_pg = sigma[n_goal:, :n_goal]
    s_pp = sigma[n_goal:, n_goal:]
    s_gg_pinv = np.linalg.pinv(s_gg, rcond=PINV_RCOND, hermitian=True)
    gain = s_pg @ s_gg_pinv  # S_pg S_gg^+
    goal_step = goal - mu[:n_goal]
    if max_step is not None:  # trust the linear regression only near its data
        length = float(np.sqrt(max(goal_step @ s_gg_pinv @ goal_step, 0.0)))
        if length > max_step:
            goal_step = goal_step * (max_step / length)
    step = gain @ goal_step  # Sigma_pg Sigma_gg^+ (g* - mu_g)
    mean = mu[n_goal:] + step_scale * step  # conditional mean, step scaled by s
    cov = s_pp - gain @ s_pg.T  # conditional covariance (Schur complement)
    return mean, 0.5 * (cov + cov.T)


class RWRSearch:
    """Ask/tell reward-weighted regression in the augmented goal-policy space.

    Parameters (keyword-only)
    -------------------------
    desired_goal : (G,) goal g* used as regression input.
    sigma0_policy : minimal exploration noise of the policy block Sigma0_policy: a scalar or (P,)
        standard deviations, or a (P, P) covariance.  Sets the final precision of the search.
    sigma0_goal : same for the goal block (default 0; see the module docstring).
    n_best : M, samples kept after sorting by reward (default max(5, 2 G), see above).
    initial_policy : (P,) centre of the initial random policies (optional).
    initial_sigma : their spread, same forms as sigma0_policy (default: sigma0_policy).
    n_initial : how many initial random policies ``ask`` draws before regressing (default 20).
    constraint : policy -> projected policy, applied to every policy returned by ``ask``.
    feasible : policy -> bool; ``ask`` redraws up to ``max_resample`` times while it is False.
    backtrack : factor on the regression step after a miss (default 0.5; 1 = plain).
    recovery : factor on it after an entry, capped at 1 (default backtrack**-0.5; 1 = plain).
    reward_fn : goal -> reward, used by ``tell`` when no reward is passed.
    seed : numpy.random.default_rng seed.
    """

    def __init__(
        self,
        *,
        desired_goal: np.ndarray,
        sigma0_policy,
        sigma0_goal=0.0,
        n_best: int | None = None,
        initial_policy: np.ndarray | None = None,
        initial_sigma=None,
        n_initial: int = 20,
        constraint: Callable[[np.ndarray], np.ndarray] | None = None,
        feasible: Callable[[np.ndarray], bool] | None = None,
        max_resample: int = 20,
        backtrack: float = DEFAULT_BACKTRACK,
        recovery: float | None = None,
        max_step: float | None = DEFAULT_MAX_STEP,
        reward_fn: Callable[[np.ndarray], float] | None = None,
        seed: int | None = None,
    ) -> None:
        self.desired_goal = np.asarray(desired_goal, dtype=float).copy()
        if self.desired_goal.ndim != 1 or not np.all(np.isfinite(self.desired_goal)):
            raise ValueError(
                f"desired_goal must be a finite (G,) vector; got {self.desired_goal.shape}"
            )
        n_goal = self.desired_goal.size
        sigma0_arr = np.asarray(sigma0_policy, dtype=float)
        if sigma0_arr.ndim == 0:
            if initial_policy is None:
                raise ValueError("a scalar sigma0_policy needs initial_policy to fix P")
            n_policy = np.asarray(initial_policy).size
        else:
            n_policy = sigma0_arr.shape[0]
        self.sigma0_policy = _as_covariance(sigma0_policy, n_policy, "sigma0_policy")
        self.sigma0_goal = _as_covariance(sigma0_goal, n_goal, "sigma0_goal", allow_zero=True)
        n_best = default_n_best(n_goal) if n_best is None else n_best
        if not (isinstance(n_best, (int, np.integer)) and n_best >= 1):
            raise ValueError(f"n_best={n_best!r}; must be an int >= 1")
        if not (isinstance(n_initial, (int, np.integer)) and n_initial >= 0):
            raise ValueError(f"n_initial={n_initial!r}; must be an int >= 0")
        if not (isinstance(max_resample, (int, np.integer)) and max_resample >= 0):
            raise ValueError(f"max_resample={max_resample!r}; must be an int >= 0")
        if not (0.0 < backtrack <= 1.0):
            raise ValueError(f"backtrack={backtrack!r}; allowed 0 < backtrack <= 1 (1 disables it)")
        recovery = float(backtrack) ** -0.5 if recovery is None else recovery
        if not (np.isfinite(recovery) and recovery >= 1.0):
            raise ValueError(f"recovery={recovery!r}; allowed: a finite factor >= 1")
        if max_step is not None and not (np.isfinite(max_step) and max_step > 0.0):
            raise ValueError(f"max_step={max_step!r}; allowed: None or a finite value > 0")
        self.max_step = None if max_step is None else float(max_step)
        self.backtrack = float(backtrack)
        self.recovery = float(recovery)
        self.n_best = int(n_best)
        self.n_initial = int(n_initial)
        self.max_resample = int(max_resample)
        if initial_policy is not None:
            initial_policy = np.asarray(initial_policy, dtype=float).copy()
            if initial_policy.shape != (n_policy,) or not np.all(np.isfinite(initial_policy)):
                raise ValueError(f"initial_policy must be a finite ({n_policy},) vector")
        self.initial_policy = initial_policy
        self.initial_cov = (
            self.sigma0_policy.copy()
            if initial_sigma is None
            else _as_covariance(initial_sigma, n_policy, "initial_sigma")
        )
        self.constraint = constraint
        self.feasible = feasible
        self.reward_fn = reward_fn
        self.rng = np.random.default_rng(seed)
        self._policies = np.empty((0, n_policy))
        self._goals = np.empty((0, n_goal))
        self._rewards = np.empty(0)
        self._step_scale = 1.0  # s, the factor on the regression step (module docstring)

    # ------------------------------------------------------------------ sizes and records
    @property
    def policy_dim(self) -> int:
        return self.sigma0_policy.shape[0]

    @property
    def goal_dim(self) -> int:
        return self.desired_goal.size

    @property
    def n_samples(self) -> int:
        return self._rewards.size

    @property
    def policies(self) -> np.ndarray:
        """All told policies, (n_samples, P), in tell order."""
        return self._policies.copy()

    @property
    def goals(self) -> np.ndarray:
        return self._goals.copy()

    @property
    def rewards(self) -> np.ndarray:
        return self._rewards.copy()

    @property
    def best(self) -> tuple[np.ndarray, np.ndarray, float]:
        """(policy, goal, reward) of the best sample so far (earliest on ties)."""
        if self.n_samples == 0:
            raise ValueError("no samples told yet")
        i = int(np.argmax(self._rewards))
        return self._policies[i].copy(), self._goals[i].copy(), float(self._rewards[i])

    def best_reward_history(self) -> np.ndarray:
        """Best reward so far after each tell, (n_samples,): non-decreasing by construction."""
        return np.maximum.accumulate(self._rewards)

    # ------------------------------------------------------------------ ask / tell
    def tell(self, policy: np.ndarray, goal: np.ndarray, reward: float | None = None) -> None:
        """Store one trial (every sample is kept)."""
        policy = np.asarray(policy, dtype=float)
        goal = np.asarray(goal, dtype=float)
        if policy.shape != (self.policy_dim,):
            raise ValueError(f"policy must have shape ({self.policy_dim},); got {policy.shape}")
        if goal.shape != (self.goal_dim,):
            raise ValueError(f"goal must have shape ({self.goal_dim},); got {goal.shape}")
        if reward is None:
            if self.reward_fn is None:
                raise ValueError("tell needs a reward (no reward_fn was given)")
            reward = self.reward_fn(goal)
        reward = float(reward)
        if not (np.all(np.isfinite(policy)) and np.all(np.isfinite(goal)) and np.isfinite(reward)):
            raise ValueError("policy, goal and reward must be finite")
        if reward < 0.0:
            raise ValueError(f"reward={reward:g}; rewards are weights and must be >= 0")
        if self.n_samples >= max(self.n_initial, 1):  # a regression-phase sample
            kept = np.sort(self._rewards)[-self.n_best :]
            entered = reward > kept[0]  # ranks above the worst kept (of all, while n < M)
            factor = self.recovery if entered else self.backtrack
            self._step_scale = min(1.0, self._step_scale * factor)
        self._policies = np.vstack([self._policies, policy])
        self._goals = np.vstack([self._goals, goal])
        self._rewards = np.append(self._rewards, reward)

    def joint_gaussian(self) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (5) over the samples so far: mean (G + P,) and covariance of zeta = [g; p]."""
        if self.n_samples == 0:
            raise ValueError("tell at least one sample first")
        return joint_gaussian(
            self._goals,
            self._policies,
            self._rewards,
            n_best=self.n_best,
            sigma0_goal=self.sigma0_goal,
            sigma0_policy=self.sigma0_policy,
        )

    def search_distribution(self) -> tuple[np.ndarray, np.ndarray]:
        """Mean (P,) and covariance (P, P) of the next policy: eq. (5) then GMR on g = g*."""
        if self.initial_policy is not None and self.n_samples < self.n_initial:
            return self.initial_policy.copy(), self.initial_cov.copy()  # initial random policies
        if self.n_samples == 0:
            raise ValueError("tell at least one sample first, or give initial_policy")
        mu, sigma = self.joint_gaussian()
        mean, cov = condition_on_goal(
            mu, sigma, self.desired_goal, max_step=self.max_step, step_scale=self._step_scale
        )
        return mean, cov

    def for_goal(
        self,
        desired_goal: np.ndarray,
        reward_fn: Callable[[np.ndarray], float],
        *,
        sigma0_goal=None,
        max_step="same",
        seed: int | None = None,
    ) -> RWRSearch:
        """A search for another desired goal that starts from this one's samples (no rollouts).

        The told (policy, achieved goal) pairs do not depend on the desired goal; their rewards
        do, so they are recomputed by ``reward_fn`` (achieved goal -> reward for the new goal)
        and eq. (5) is refitted on the best M for it.  The new search regresses at once
        (``n_initial`` 0, step factor 1); its first ``search_distribution()`` is that refitted
        joint Gaussian conditioned on ``desired_goal``.  ``sigma0_goal`` replaces the goal-block
        ridge (default: this search's), ``max_step`` the trust region (default "same": this
        search's; None: off), ``seed`` seeds its draws.  Settings otherwise as here.
        """
        goal = np.asarray(desired_goal, dtype=float)
        if goal.shape != (self.goal_dim,) or not np.all(np.isfinite(goal)):
            raise ValueError(f"desired_goal must be a finite ({self.goal_dim},) vector")
        if self.n_samples == 0:
            raise ValueError("this search has no samples to start another goal from")
        search = RWRSearch(
            desired_goal=goal,
            sigma0_policy=self.sigma0_policy,
            sigma0_goal=self.sigma0_goal if sigma0_goal is None else sigma0_goal,
            n_best=self.n_best,
            n_initial=0,
            constraint=self.constraint,
            feasible=self.feasible,
            max_resample=self.max_resample,
            backtrack=self.backtrack,
            recovery=self.recovery,
            max_step=self.max_step if max_step == "same" else max_step,
            reward_fn=reward_fn,
            seed=seed,
        )
        rewards = np.array([float(reward_fn(g)) for g in self._goals])
        if not (np.all(np.isfinite(rewards)) and np.all(rewards >= 0.0)):
            raise ValueError("reward_fn must return finite rewards >= 0")
        search._policies, search._goals = self._policies.copy(), self._goals.copy()
        search._rewards = rewards
        return search

    def _draw(self, mean: np.ndarray, chol: np.ndarray) -> np.ndarray:
        return mean + chol @ self.rng.standard_normal(mean.size)

    def ask(self) -> np.ndarray:
        """Next policy to try (P,), satisfying ``constraint`` / ``feasible`` when given."""
        mean, cov = self.search_distribution()
        try:
            chol = np.linalg.cholesky(cov)
        except np.linalg.LinAlgError:  # round-off only: cov >= Sigma0_policy > 0
            vals, vecs = np.linalg.eigh(cov)
            chol = vecs * np.sqrt(np.maximum(vals, 0.0))
        policy = self._draw(mean, chol)
        if self.feasible is not None:
            tries = 0
            while not self.feasible(policy) and tries < self.max_resample:
                policy = self._draw(mean, chol)
                tries += 1
        if self.constraint is not None:
            policy = np.asarray(self.constraint(policy), dtype=float)
            if policy.shape != (self.policy_dim,):
                raise ValueError(
                    f"constraint returned shape {policy.shape}; need ({self.policy_dim},)"
                )
        if self.feasible is not None and not self.feasible(policy):
            raise RuntimeError(
                f"no feasible policy in {self.max_resample + 1} draws and no constraint projection "
                "made it feasible; give a constraint (projection) or raise max_resample"
            )
        return policy

    # ------------------------------------------------------------------ checkpoint
    def state_dict(self) -> dict:
        """Everything needed to resume bit-identically: numpy arrays, ints, and the rng state
        (``rng.bit_generator.state``, a dict of Python ints).  Callables are not included."""
        return {
            "desired_goal": self.desired_goal.copy(),
            "sigma0_policy": self.sigma0_policy.copy(),
            "sigma0_goal": self.sigma0_goal.copy(),
            "n_best": self.n_best,
            "initial_policy": None if self.initial_policy is None else self.initial_policy.copy(),
            "initial_cov": self.initial_cov.copy(),
            "n_initial": self.n_initial,
            "max_resample": self.max_resample,
            "backtrack": self.backtrack,
            "recovery": self.recovery,
            "max_step": self.max_step,
            "step_scale": self._step_scale,
            "policies": self._policies.copy(),
            "goals": self._goals.copy(),
            "rewards": self._rewards.copy(),
            "rng_state": self.rng.bit_generator.state,
        }

    @classmethod
    def from_state_dict(
        cls,
        state: dict,
        *,
        constraint: Callable[[np.ndarray], np.ndarray] | None = None,
        feasible: Callable[[np.ndarray], bool] | None = None,
        reward_fn: Callable[[np.ndarray], float] | None = None,
    ) -> RWRSearch:
        """Resume from ``state_dict()``; pass the callables again (they are not stored)."""
        search = cls(
            desired_goal=state["desired_goal"],
            sigma0_policy=state["sigma0_policy"],
            sigma0_goal=state["sigma0_goal"],
            n_best=int(state["n_best"]),
            initial_policy=state["initial_policy"],
            initial_sigma=state["initial_cov"],
            n_initial=int(state["n_initial"]),
            constraint=constraint,
            feasible=feasible,
            max_resample=int(state["max_resample"]),
            backtrack=float(state["backtrack"]),
            recovery=float(state["recovery"]),
            max_step=state["max_step"],
            reward_fn=reward_fn,
        )
        search._policies = np.array(state["policies"], dtype=float).reshape(-1, search.policy_dim)
        search._goals = np.array(state["goals"], dtype=float).reshape(-1, search.goal_dim)
        search._rewards = np.array(state["rewards"], dtype=float).reshape(-1)
        search._step_scale = float(state["step_scale"])
        search.rng.bit_generator.state = state["rng_state"]
        return search

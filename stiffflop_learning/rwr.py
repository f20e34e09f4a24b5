"""Self-refinement by iterative reward-weighted regression (Malekzadeh, Calinon et al. 2014, eq. 5).

``RWRSearch`` is the ask/tell search: each ``ask`` sorts all samples told so far by reward,
keeps the best M, fits eq. (5) and conditions it on the desired goal g* (the maths, with its
notation, is ``stiffflop_learning.rwr_regression``), then draws the next policy.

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

Per direction (``direction_step``, default None = off).  Before that, the goal step's component
along each principal direction of Sigma_gg (as its pseudo-inverse keeps them) can be capped at
``direction_step`` of that direction's std.  The ball alone lets one direction that the kept
samples span thinly, and that the goal lies far along, take the whole length, and shortens the
step along the well-spanned ones with it (the imitation of a helix: 43 std along a direction
of 62 um spread, 3.6 along the widest).  The experiment sets
``ExperimentConfig.rwr_direction_step`` = 2 (measured in ``docs/recordings_study.md``).

Before ``n_initial`` samples have been told (the paper: 20 random policies), ``ask`` draws from
N(initial_policy, initial covariance) instead.  Hard limits: ``feasible`` (policy -> bool) makes
``ask`` redraw up to ``max_resample`` times, then ``constraint`` (policy -> projected policy) is
applied.  The projection's answer is returned as it is: a point projected onto the boundary of
a feasible set lies on it only to round-off (``p / max(1, |p|)`` has norm 1 + 1 ulp on some
CPUs), so checking it again with a strict ``feasible`` would fail on one machine and pass on
another.  Without a ``constraint``, a draw that is still infeasible after the redraws is an
error.

New goals (``RWRSearch.for_goal``).  The same samples serve another desired goal g': the
achieved goals are facts about the policies, only the rewards depend on g*.  ``for_goal``
rescores them for g', refits eq. (5) and conditions on g' (``joint_gaussian`` and
``condition_on_goal`` are the two steps as functions), so the policy for g' costs no rollout
and the search can go on from there.  A refined search's kept goals are clustered near the old
g*, so a g' several mm away lies many of their std outside them: a goal-block ridge
``sigma0_goal`` limits that extrapolation
(``stiffflop_learning.experiment.studies.new_goals``: measured).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from .rwr_regression import (
    as_covariance,
    condition_on_goal,
    default_n_best,
    joint_gaussian,
)

__all__ = [
    "DEFAULT_BACKTRACK",
    "DEFAULT_DIRECTION_STEP",
    "DEFAULT_MAX_STEP",
    "DEFAULT_RECOVERY",
    "RWRSearch",
    "RWRSettings",
    "STATE_ADDED",
]

DEFAULT_BACKTRACK = 0.5  # regression step factor on a miss (see module docstring)
DEFAULT_RECOVERY = DEFAULT_BACKTRACK**-0.5  # and on an entry, capped at a full step
DEFAULT_MAX_STEP = None  # longest goal step in std of the kept goals; None: no limit
DEFAULT_DIRECTION_STEP = None  # longest goal step along each principal direction; None: none
# keys of ``state_dict()`` added after the first checkpoints were written, and their value in a
# state written before them: such a search had no cap per direction
STATE_ADDED = {"direction_step": None}


@dataclasses.dataclass(frozen=True, kw_only=True, eq=False)
class RWRSettings:
    """The hyper-parameters of an ``RWRSearch`` (module docstring: what each does, measured).

    Checked when made (one ``ValueError`` line each), except the noise shapes, which need the
    search's sizes G and P and are checked by ``RWRSearch``.  ``eq=False``: the noise fields may
    be arrays, so two settings are equal only if they are the same object.

    Fields (keyword-only)
    ---------------------
    sigma0_policy : minimal exploration noise of the policy block Sigma0_policy: a scalar or (P,)
        standard deviations, or a (P, P) covariance, in the policy's units.  Sets the final
        precision of the search; a scalar needs the search's ``initial_policy`` to fix P.
    sigma0_goal : same for the goal block, (G,) or (G, G), in the goal's units (default 0).
    initial_sigma : spread of the initial random policies, same forms as sigma0_policy
        (default: sigma0_policy).
    n_best : M, samples kept after sorting by reward (default None: max(5, 2 G)).
    n_initial : how many initial random policies ``ask`` draws before regressing (default 20).
    max_resample : redraws of an infeasible draw before ``constraint`` (default 20).
    backtrack : factor on the regression step after a miss, 0 < backtrack <= 1 (default 0.5;
        1 = plain).
    recovery : factor on it after an entry, capped at 1, >= 1 (default None:
        backtrack**-0.5; 1 = plain).
    max_step : longest goal step, in std of the kept goals (default None: no limit).
    direction_step : longest goal step along each principal direction of the kept goals, in
        that direction's std, applied before ``max_step`` (default None: no limit).
    """

    sigma0_policy: float | np.ndarray
    sigma0_goal: float | np.ndarray = 0.0
    initial_sigma: float | np.ndarray | None = None
    n_best: int | None = None
    n_initial: int = 20
    max_resample: int = 20
    backtrack: float = DEFAULT_BACKTRACK
    recovery: float | None = None
    max_step: float | None = DEFAULT_MAX_STEP
    direction_step: float | None = DEFAULT_DIRECTION_STEP

    def __post_init__(self) -> None:
        n_best, n_initial, max_resample = self.n_best, self.n_initial, self.max_resample
        if n_best is not None and not (isinstance(n_best, (int, np.integer)) and n_best >= 1):
            raise ValueError(f"n_best={n_best!r}; must be an int >= 1")
        if not (isinstance(n_initial, (int, np.integer)) and n_initial >= 0):
            raise ValueError(f"n_initial={n_initial!r}; must be an int >= 0")
        if not (isinstance(max_resample, (int, np.integer)) and max_resample >= 0):
            raise ValueError(f"max_resample={max_resample!r}; must be an int >= 0")
        backtrack, recovery, max_step = self.backtrack, self.recovery, self.max_step
        if not (0.0 < backtrack <= 1.0):
            raise ValueError(f"backtrack={backtrack!r}; allowed 0 < backtrack <= 1 (1 disables it)")
        if recovery is not None and not (np.isfinite(recovery) and recovery >= 1.0):
            raise ValueError(f"recovery={recovery!r}; allowed: a finite factor >= 1")
        for name, value in (("max_step", max_step), ("direction_step", self.direction_step)):
            if value is not None and not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"{name}={value!r}; allowed: None or a finite value > 0")


class RWRSearch:
    """Ask/tell reward-weighted regression in the augmented goal-policy space.

    Parameters
    ----------
    desired_goal : (G,) goal g* used as regression input.
    settings : the hyper-parameters (``RWRSettings``: noise, M, initial batch, step size).
    initial_policy : (P,) centre of the initial random policies (keyword-only, optional).
    constraint : policy -> projected policy, applied to every policy returned by ``ask``.
    feasible : policy -> bool; ``ask`` redraws up to ``settings.max_resample`` times while it is
        False.
    reward_fn : goal -> reward, used by ``tell`` when no reward is passed.
    seed : numpy.random.default_rng seed.
    """

    def __init__(
        self,
        desired_goal: np.ndarray,
        settings: RWRSettings,
        *,
        initial_policy: np.ndarray | None = None,
        constraint: Callable[[np.ndarray], np.ndarray] | None = None,
        feasible: Callable[[np.ndarray], bool] | None = None,
        reward_fn: Callable[[np.ndarray], float] | None = None,
        seed: int | None = None,
    ) -> None:
        if not isinstance(settings, RWRSettings):
            raise TypeError(f"settings must be an RWRSettings; got {type(settings).__name__}")
        self.desired_goal = np.asarray(desired_goal, dtype=float).copy()
        if self.desired_goal.ndim != 1 or not np.all(np.isfinite(self.desired_goal)):
            raise ValueError(
                f"desired_goal must be a finite (G,) vector; got {self.desired_goal.shape}"
            )
        n_goal = self.desired_goal.size
        sigma0_arr = np.asarray(settings.sigma0_policy, dtype=float)
        if sigma0_arr.ndim == 0:
            if initial_policy is None:
                raise ValueError("a scalar sigma0_policy needs initial_policy to fix P")
            n_policy = np.asarray(initial_policy).size
        else:
            n_policy = sigma0_arr.shape[0]
        self.sigma0_policy = as_covariance(settings.sigma0_policy, n_policy, "sigma0_policy")
        self.sigma0_goal = as_covariance(
            settings.sigma0_goal, n_goal, "sigma0_goal", allow_zero=True
        )
        n_best = default_n_best(n_goal) if settings.n_best is None else settings.n_best
        backtrack, recovery = settings.backtrack, settings.recovery
        recovery = float(backtrack) ** -0.5 if recovery is None else recovery
        self.max_step = None if settings.max_step is None else float(settings.max_step)
        direction_step = settings.direction_step
        self.direction_step = None if direction_step is None else float(direction_step)
        self.backtrack = float(backtrack)
        self.recovery = float(recovery)
        self.n_best = int(n_best)
        self.n_initial = int(settings.n_initial)
        self.max_resample = int(settings.max_resample)
        if initial_policy is not None:
            initial_policy = np.asarray(initial_policy, dtype=float).copy()
            if initial_policy.shape != (n_policy,) or not np.all(np.isfinite(initial_policy)):
                raise ValueError(f"initial_policy must be a finite ({n_policy},) vector")
        self.initial_policy = initial_policy
        self.initial_cov = (
            self.sigma0_policy.copy()
            if settings.initial_sigma is None
            else as_covariance(settings.initial_sigma, n_policy, "initial_sigma")
        )
        self.constraint = constraint
        self.feasible = feasible
        self.reward_fn = reward_fn
        self.rng = np.random.default_rng(seed)
        self._policies = np.empty((0, n_policy))
        self._goals = np.empty((0, n_goal))
        self._rewards = np.empty(0)
        self._step_scale = 1.0  # s, the factor on the regression step (module docstring)

    @property
    def settings(self) -> RWRSettings:
        """The settings this search runs with, resolved: noise as covariances (P, P) and
        (G, G), ``initial_sigma`` the initial covariance, M and the recovery factor filled in."""
        return RWRSettings(
            sigma0_policy=self.sigma0_policy.copy(),
            sigma0_goal=self.sigma0_goal.copy(),
            initial_sigma=self.initial_cov.copy(),
            n_best=self.n_best,
            n_initial=self.n_initial,
            max_resample=self.max_resample,
            backtrack=self.backtrack,
            recovery=self.recovery,
            max_step=self.max_step,
            direction_step=self.direction_step,
        )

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
            mu,
            sigma,
            self.desired_goal,
            max_step=self.max_step,
            direction_step=self.direction_step,
            step_scale=self._step_scale,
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
        search's ``max_step`` and ``direction_step``; None or a value: that ``max_step`` and no
        ``direction_step``), ``seed`` seeds its draws.  Settings otherwise as here.
        """
        goal = np.asarray(desired_goal, dtype=float)
        if goal.shape != (self.goal_dim,) or not np.all(np.isfinite(goal)):
            raise ValueError(f"desired_goal must be a finite ({self.goal_dim},) vector")
        if self.n_samples == 0:
            raise ValueError("this search has no samples to start another goal from")
        settings = dataclasses.replace(
            self.settings,
            sigma0_goal=self.sigma0_goal if sigma0_goal is None else sigma0_goal,
            initial_sigma=None,  # no initial batch: its covariance is Sigma0_policy
            n_initial=0,
            max_step=self.max_step if max_step == "same" else max_step,
            direction_step=self.direction_step if max_step == "same" else None,
        )
        search = RWRSearch(
            goal,
            settings,
            constraint=self.constraint,
            feasible=self.feasible,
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
        elif self.feasible is not None and not self.feasible(policy):
            raise RuntimeError(
                f"no feasible policy in {self.max_resample + 1} draws; give a constraint "
                "(projection) or raise max_resample"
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
            "direction_step": self.direction_step,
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
        settings = RWRSettings(
            sigma0_policy=state["sigma0_policy"],
            sigma0_goal=state["sigma0_goal"],
            initial_sigma=state["initial_cov"],
            n_best=int(state["n_best"]),
            n_initial=int(state["n_initial"]),
            max_resample=int(state["max_resample"]),
            backtrack=float(state["backtrack"]),
            recovery=float(state["recovery"]),
            max_step=state["max_step"],
            direction_step=state.get("direction_step", STATE_ADDED["direction_step"]),
        )
        search = cls(
            state["desired_goal"],
            settings,
            initial_policy=state["initial_policy"],
            constraint=constraint,
            feasible=feasible,
            reward_fn=reward_fn,
        )
        search._policies = np.array(state["policies"], dtype=float).reshape(-1, search.policy_dim)
        search._goals = np.array(state["goals"], dtype=float).reshape(-1, search.goal_dim)
        search._rewards = np.array(state["rewards"], dtype=float).reshape(-1)
        search._step_scale = float(state["step_scale"])
        search.rng.bit_generator.state = state["rng_state"]
        return search

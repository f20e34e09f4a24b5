"""A contextual policy over a family of goals: eq. (5) refined on goals drawn around the
demonstration's (goal babbling with reward-weighted regression).

Why.  A search refined for one goal keeps samples whose achieved goals sit within a fraction
of a mm of it; conditioning its eq. (5) Gaussian on a goal 10-20 mm away extrapolates the
linear regression far outside its data (``studies.new_goals``: 12.9 mm at 0 rollouts for a
20 mm shift).  Here the samples are spread over the goals themselves, so that every goal of
the family has samples around it.

What.  ``ContextualRWR`` holds every rollout's (policy p, achieved goal g) pair.  Those pairs
do not depend on any desired goal; rewards do.  For a goal g* (``policy_for``):

1. every sample is scored for g*: r = 1/3 sum_t exp(-delta |g_t - g*_t|), the paper's reward
   with its own bandwidth ``delta`` (``ContextualSettings.delta``);
2. eq. (5) is fitted over the best M (``rwr_regression.joint_gaussian``): the reward-weighted
   Gaussian of [g; p], with the ridges Sigma0_goal and Sigma0_policy;
3. it is conditioned on g* (``rwr_regression.condition_on_goal``): the policy's mean and
   covariance.

So the best M for g* are the samples whose achieved goals lie nearest it, and the regression
is local: a locally weighted linear inverse model, with eq. (5) as the weighted fit.

Training (``ask``): each round draws goals from a ``GoalFamily``, asks one policy per goal
(step 3's mean plus a draw of its covariance, or of the samples' initial spread:
``ContextualSettings.exploration``), and ``tell`` stores what the rollouts achieved.  At the
start the samples are the demonstration and ``n_initial`` random policies around it (the
experiment's own start).  A drawn goal far from every sample would make the regression
extrapolate; while training, the goal step g* - mu_g is shortened to at most
``max_goal_step`` (m, the mean over the three tips), so the samples spread outwards a few mm
per round.  ``policy_for`` takes no such limit unless asked: it answers the goal itself.

Measured (``docs/contextual.md``, with its commands): the mean tip distance at 0 rollouts over
held-out goals of the 20 mm family inside the arm's workspace, trained on 2000 physics
rollouts: 0.59, 1.98 and 2.33 mm over three seeds (13.7-13.9 mm at the initial samples;
with the controller's tip projection limited to 10 steps, as it was then: with 30, seed 0
ends at 0.66 mm).
Trained on kinematics and measured on the physics, 1.20-4.65 mm over three seeds: the
kinematic model has no pressure limits, so on a few goals it finds policies the physics must
clip; 0.67-1.75 mm with ``exploration="initial"``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from stiffflop_learning.rwr import RWRSearch
from stiffflop_learning.rwr_regression import (
    as_covariance,
    condition_on_goal,
    joint_gaussian,
    reward_from_distances,
)

__all__ = ["EXPLORATIONS", "ContextualRWR", "ContextualSettings", "GoalFamily", "goal_ball"]

STATE_FORMAT = "stiffflop-contextual-rwr"
STATE_VERSION = 1
# How a training policy is drawn around its goal's conditional mean (``ContextualSettings``).
EXPLORATIONS = ("conditional", "initial")
# Settings added after the first states and study.json files were written, with the value those
# ran with.  A state stores its settings flat, by the same names (``state_dict``), and a study's
# study.json under "settings", so one table serves both.
SETTINGS_ADDED = {"exploration": "conditional"}


@dataclasses.dataclass(frozen=True)
class GoalFamily:
    """Goals (9,) m: a reference goal (three tips at t = 0.2, 0.5, 1, base frame) translated
    as a whole by a displacement u drawn uniformly from the ball |u| <= ``radius`` m.

    The three tips move together, so a goal of the family is the demonstrated reach carried
    to another place; ``radius`` bounds how far every tip moves.
    """

    centre: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        centre = np.asarray(self.centre, dtype=float)
        if centre.shape != (9,) or not np.all(np.isfinite(centre)):
            raise ValueError(f"centre must be a finite (9,) goal in m; got shape {centre.shape}")
        radius = self.radius
        if isinstance(radius, bool) or not (np.isfinite(radius) and radius > 0):
            raise ValueError(f"radius={radius!r} m; must be finite and > 0")
        object.__setattr__(self, "centre", centre.copy())
        object.__setattr__(self, "radius", float(radius))

    def displacements(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """n displacements (n, 3) m, uniform in the ball: a direction uniform on the sphere,
        a length radius U^(1/3)."""
        direction = rng.standard_normal((n, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        return direction * (self.radius * rng.random((n, 1)) ** (1.0 / 3.0))

    def goals(self, displacements: np.ndarray) -> np.ndarray:
        """The goals (n, 9) of displacements (n, 3)."""
        u = np.asarray(displacements, dtype=float).reshape(-1, 3)
        return self.centre + np.tile(u, 3)

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """n goals (n, 9) of the family."""
        return self.goals(self.displacements(rng, n))


def goal_ball(centre, radius: float) -> GoalFamily:
    """The family of ``centre`` translated within ``radius`` m (``GoalFamily``)."""
    return GoalFamily(np.asarray(centre, dtype=float), radius)


@dataclasses.dataclass(frozen=True, kw_only=True)
class ContextualSettings:
    """What a ``ContextualRWR`` fits and how it explores (module docstring; measured in
    ``docs/contextual.md``).

    delta : 1/m, the reward's bandwidth for choosing and weighing a goal's samples (default
        300: over the 20 mm family, 300 gave 0.61 mm at 3000 kinematic rollouts, 200 0.85 mm,
        500 0.77 mm; the experiment's 100 fits one goal, not a neighbourhood).
    n_best : M, the samples of eq. (5) (default 30, the experiment's).
    sigma0_goal : m, std of the goal-block ridge (default 0.3 mm: on kinematics 0.60 mm at
        2000 rollouts, against 1.79 mm at 1 mm; 3 mm stopped the regression).  Trained on
        physics over unreachable goals too, 0.3 mm alone let a held-out goal go 132 mm off;
        ``max_policy_step`` 4 bounds that.
    max_goal_step : m, the longest goal step while training (default 8 mm; 2 mm spread the
        samples too slowly, 5.0 mm at 1000 rollouts against 2.8 mm).
    n_initial : the demonstration and random policies around it before the first regression
        (default 30, the experiment's).
    max_policy_step : the longest step of the conditional mean from the fit's policy mean, in
        std of the fitted policies (Mahalanobis under their covariance; None: no bound).
        Default 4: trained on physics, 2000 rollouts reached 0.89 mm with it and 1.69 mm at 8
        (one round schedule, 10 goals); on kinematics it costs 0.60 -> 0.90 mm.
    exploration : what a training policy is drawn from around its goal's conditional mean
        (``EXPLORATIONS``): ``"conditional"`` (default), eq. (5)'s conditional covariance;
        ``"initial"``, the spread the samples started with (``initial_sigma``).  The
        conditional covariance of a goal's best M is mostly their spread along directions that
        do not move the goal; drawn from, it keeps that spread, so a goal's best M can mix
        policies far apart.  The initial spread also moves the goal.  Measured at 2000
        training rollouts from isotropic initial draws (``docs/contextual.md``): "initial" is
        better trained on kinematics (0.64 against 1.14 mm on kinematics, six seeds; 1.27
        against 2.43 mm measured on the physics, three seeds), and not trained on the physics
        (1.79 against 1.63 mm, three seeds), so the default stays.
    """

    delta: float = 300.0
    n_best: int = 30
    sigma0_goal: float = 3e-4
    max_goal_step: float | None = 8e-3
    n_initial: int = 30
    max_policy_step: float | None = 4.0
    exploration: str = "conditional"

    def __post_init__(self) -> None:
        if self.exploration not in EXPLORATIONS:
            raise ValueError(
                f"exploration={self.exploration!r}; allowed: {', '.join(EXPLORATIONS)}"
            )
        for name in ("delta", "sigma0_goal"):
            value = getattr(self, name)
            if isinstance(value, bool) or not np.isfinite(value) or value < 0:
                raise ValueError(f"{name}={value!r}; must be finite and >= 0")
        if self.delta <= 0:
            raise ValueError(f"delta={self.delta!r} 1/m; must be > 0")
        for name in ("max_goal_step", "max_policy_step"):
            step = getattr(self, name)
            if step is not None and (
                isinstance(step, bool) or not (np.isfinite(step) and step > 0)
            ):
                raise ValueError(f"{name}={step!r}; must be finite and > 0, or None")
        for name, low in (("n_best", 2), ("n_initial", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"{name}={value!r}; must be an integer >= {low}")


class ContextualRWR:
    """Eq. (5) over samples spread across a family of goals (module docstring).

    - ``initial_policy`` (P,): the demonstration's policy, rollout 0;
    - ``sigma0_policy`` (P,) or a scalar: stds of the policy-block ridge (the experiment's
      sigma0 times the policy's natural scale);
    - ``initial_sigma``: the initial random policies' spread around it, (P,) stds or a (P, P)
      covariance (the experiment's ``search.initial.initial_covariance``: along the
      directions that move the goal);
    - ``seed``: the draws' generator (``numpy.random.default_rng``).
    """

    def __init__(
        self,
        initial_policy,
        *,
        sigma0_policy,
        initial_sigma,
        settings: ContextualSettings | None = None,
        seed=None,
    ):
        self.settings = ContextualSettings() if settings is None else settings
        self.initial_policy = np.asarray(initial_policy, dtype=float).copy()
        if self.initial_policy.ndim != 1 or not np.all(np.isfinite(self.initial_policy)):
            raise ValueError("initial_policy must be a finite (P,) vector")
        n_policy = self.initial_policy.size
        self._sigma0_std = np.broadcast_to(np.asarray(sigma0_policy, dtype=float), (n_policy,))
        self._sigma0_std = self._sigma0_std.copy()  # kept as given: the state stores it
        self._sigma0_policy = as_covariance(self._sigma0_std, n_policy, "sigma0_policy")
        self._initial_sigma = np.asarray(initial_sigma, dtype=float).copy()  # as given: state
        if self._initial_sigma.ndim == 2:  # a covariance: drawn through its Cholesky factor
            cov = as_covariance(self._initial_sigma, n_policy, "initial_sigma")
            self._initial_factor = np.linalg.cholesky(cov)
        else:  # stds, drawn coordinate by coordinate (as every state before covariances)
            std = np.broadcast_to(self._initial_sigma, (n_policy,))
            if not np.all(np.isfinite(std)) or np.any(std < 0):
                raise ValueError("initial_sigma must be finite and >= 0")
            self._initial_factor = std.copy()
        self._sigma0_goal = as_covariance(self.settings.sigma0_goal, 9, "sigma0_goal", True)
        self.rng = np.random.default_rng(seed)
        self._policies = np.empty((0, n_policy))
        self._goals = np.empty((0, 9))
        self._asked = 0

    # ---- the samples -------------------------------------------------------------------
    @property
    def n_samples(self) -> int:
        return self._goals.shape[0]

    @property
    def policies(self) -> np.ndarray:
        return self._policies.copy()

    @property
    def goals(self) -> np.ndarray:
        return self._goals.copy()

    @property
    def asked(self) -> int:
        """Policies handed out by ``ask`` so far (rollouts, failed ones included)."""
        return self._asked

    @property
    def sigma0_policy(self) -> np.ndarray:
        """The policy-block ridge Sigma0_policy (P, P)."""
        return self._sigma0_policy.copy()

    def tell(self, policies, achieved_goals) -> None:
        """Store rollouts: policies (n, P) and the goals (n, 9) m they achieved.  A failed
        rollout has no achieved goal: leave it out (it says nothing about any goal)."""
        policies = np.asarray(policies, dtype=float).reshape(-1, self._policies.shape[1])
        goals = np.asarray(achieved_goals, dtype=float).reshape(-1, 9)
        if policies.shape[0] != goals.shape[0]:
            raise ValueError(f"{policies.shape[0]} policies but {goals.shape[0]} goals")
        if not (np.all(np.isfinite(policies)) and np.all(np.isfinite(goals))):
            raise ValueError("policies and achieved goals must be finite")
        self._policies = np.vstack([self._policies, policies])
        self._goals = np.vstack([self._goals, goals])

    # ---- the policy for a goal -----------------------------------------------------------
    def rewards_for(self, goal) -> np.ndarray:
        """Every sample's reward for ``goal`` (n,), the paper's with bandwidth ``delta``."""
        goal = np.asarray(goal, dtype=float).reshape(3, 3)
        distances = np.linalg.norm(self._goals.reshape(-1, 3, 3) - goal, axis=-1)
        return reward_from_distances(distances, self.settings.delta)

    def policy_for(self, goal, *, max_goal_step: float | None = None) -> tuple:
        """The mean (P,) and covariance (P, P) of the policy for ``goal`` (9,) m: eq. (5) over
        the best M samples for it, conditioned on it (module docstring).  ``max_goal_step``
        (m): shorten the goal step to that mean tip distance from the fit's goal mean."""
        goal = np.asarray(goal, dtype=float)
        if goal.shape != (9,) or not np.all(np.isfinite(goal)):
            raise ValueError(f"goal must be a finite (9,) vector in m; got shape {goal.shape}")
        if self.n_samples < 2:
            raise ValueError("tell at least two samples before asking for a goal's policy")
        mu, sigma = joint_gaussian(
            self._goals,
            self._policies,
            self.rewards_for(goal),
            n_best=self.settings.n_best,
            sigma0_goal=self._sigma0_goal,
            sigma0_policy=self._sigma0_policy,
        )
        if max_goal_step is not None:
            step = goal - mu[:9]
            length = float(np.linalg.norm(step.reshape(3, 3), axis=1).mean())
            if length > max_goal_step:
                goal = mu[:9] + step * (max_goal_step / length)
        mean, cov = condition_on_goal(mu, sigma, goal)
        limit = self.settings.max_policy_step
        if limit is not None:  # no further than ``limit`` std of the fitted policies
            move = mean - mu[9:]
            length = float(np.sqrt(max(move @ np.linalg.solve(sigma[9:, 9:], move), 0.0)))
            if length > limit:
                mean = mu[9:] + move * (limit / length)
        return mean, cov

    def as_rwr_search(self) -> RWRSearch:
        """An ``RWRSearch`` holding these samples and ridges, for ``RWRSearch.for_goal``: with
        this policy's ``delta`` and ``sigma0_goal``, its first search distribution for a goal is
        ``policy_for(goal)`` where ``max_policy_step`` does not cut it (``stiffflop new-goals``
        takes ``policy_for``'s answer as its rollout 0 and these samples for the rest).  Its own
        desired goal and rewards are placeholders: ``for_goal`` rescores every sample."""
        if self.n_samples < 2:
            raise ValueError("tell at least two samples before handing them to a search")
        n_policy = self.initial_policy.size
        return RWRSearch.from_state_dict(
            {
                "desired_goal": self._goals.mean(axis=0),
                "sigma0_policy": self._sigma0_policy,
                "sigma0_goal": self._sigma0_goal,
                "n_best": self.settings.n_best,
                "initial_policy": None,
                "initial_cov": self._sigma0_policy,
                "n_initial": 0,
                "max_resample": 20,
                "backtrack": 1.0,
                "recovery": 1.0,
                "max_step": None,
                "step_scale": 1.0,
                "policies": self._policies.reshape(-1, n_policy),
                "goals": self._goals,
                "rewards": np.zeros(self.n_samples),
                "rng_state": np.random.default_rng(0).bit_generator.state,
            }
        )

    def policies_for(self, goals) -> np.ndarray:
        """The mean policies (n, P) for goals (n, 9): the contextual policy, no exploration."""
        return np.array([self.policy_for(g)[0] for g in np.asarray(goals, dtype=float)])

    # ---- training --------------------------------------------------------------------------
    def ask(self, goals) -> np.ndarray:
        """One policy per goal (n, 9) to roll out (n, P).  The first ``n_initial`` asked are
        the demonstration and random policies around it; then each goal's conditional mean
        (``policy_for`` with the training step limit) plus a draw of the spread that
        ``settings.exploration`` names."""
        goals = np.asarray(goals, dtype=float).reshape(-1, 9)
        out = []
        for goal in goals:
            if self._asked < self.settings.n_initial:
                policy = self.initial_policy.copy()
                if self._asked:
                    policy += self._initial_draw()
            else:
                mean, cov = self.policy_for(goal, max_goal_step=self.settings.max_goal_step)
                if self.settings.exploration == "initial":
                    policy = mean + self._initial_draw()
                else:
                    values, vectors = np.linalg.eigh(cov)  # cov >= Sigma0_policy but round-off
                    policy = mean + (vectors * np.sqrt(np.maximum(values, 0.0))) @ (
                        self.rng.standard_normal(mean.size)
                    )
            out.append(policy)
            self._asked += 1
        return np.array(out)

    def _initial_draw(self) -> np.ndarray:
        """One draw of the initial spread (``initial_sigma``'s stds or covariance)."""
        z = self.rng.standard_normal(self.initial_policy.size)
        factor = self._initial_factor
        return factor * z if factor.ndim == 1 else factor @ z

    @property
    def in_initial_phase(self) -> bool:
        """Whether ``ask`` still hands out the initial policies (they ignore the goals)."""
        return self._asked < self.settings.n_initial

    # ---- checkpoint ------------------------------------------------------------------------
    def state_dict(self) -> dict:
        """Arrays and plain values that ``from_state_dict`` resumes from, bit for bit."""
        s = self.settings
        return {
            "format": STATE_FORMAT,
            "version": STATE_VERSION,
            "initial_policy": self.initial_policy.copy(),
            "sigma0_policy": self._sigma0_std.copy(),
            "initial_sigma": self._initial_sigma.copy(),
            "delta": s.delta,
            "n_best": s.n_best,
            "sigma0_goal": s.sigma0_goal,
            "max_goal_step": s.max_goal_step,
            "n_initial": s.n_initial,
            "max_policy_step": s.max_policy_step,
            "exploration": s.exploration,
            "policies": self._policies.copy(),
            "goals": self._goals.copy(),
            "asked": self._asked,
            "rng_state": self.rng.bit_generator.state,
        }

    @classmethod
    def from_state_dict(cls, state: dict) -> ContextualRWR:
        if state.get("format") != STATE_FORMAT or int(state.get("version", -1)) != STATE_VERSION:
            raise ValueError(
                f"not a contextual policy state (format {state.get('format')!r}, version "
                f"{state.get('version')!r}; expected {STATE_FORMAT!r} {STATE_VERSION})"
            )
        state = {**SETTINGS_ADDED, **state}
        steps = {k: state[k] for k in ("max_goal_step", "max_policy_step")}
        settings = ContextualSettings(
            **{k: None if v is None else float(v) for k, v in steps.items()},
            delta=float(state["delta"]),
            n_best=int(state["n_best"]),
            sigma0_goal=float(state["sigma0_goal"]),
            n_initial=int(state["n_initial"]),
            exploration=state["exploration"],
        )
        search = cls(
            state["initial_policy"],
            sigma0_policy=state["sigma0_policy"],
            initial_sigma=state["initial_sigma"],
            settings=settings,
        )
        search._policies = np.array(state["policies"], dtype=float).reshape(
            -1, search.initial_policy.size
        )
        search._goals = np.array(state["goals"], dtype=float).reshape(-1, 9)
        search._asked = int(state["asked"])
        search.rng.bit_generator.state = state["rng_state"]
        return search

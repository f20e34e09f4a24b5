"""The searches of the experiment behind one ask/tell interface (pycma's ``OOOptimizer`` style).

``Search.ask(number)`` proposes up to ``number`` policies, ``Search.tell(policies, rollouts)``
reports their outcomes, and ``state_dict``/``load_state_dict`` save and restore the search as
plain data (JSON-safe: numbers, lists, dicts), so that a checkpoint can never run code.

- ``RWR``: the paper's reward-weighted regression (``stiffflop_learning.rwr.RWRSearch``, eq. 5).
  Rollout 0 is the demonstration's own policy; rollouts 1 .. n_initial-1 are drawn from
  N(theta_demo, Sigma_init), ``initial_spread`` natural-scale units of total spread along the
  directions that move the goal (``initial``; or isotropic, the paper's draw), then one new
  policy per iteration from the conditional Gaussian given the desired goal.  A failed rollout
  (reward 0) is told with the goal it aimed at.
- ``ConditionedRWR``: RWR for a goal the search was not refined for, from a refined RWR's
  samples: rollout 0 is the refined eq. (5) Gaussian conditioned on the new goal (no new
  rollout went into it), then one regression draw per iteration.
- ``CMAES``: the baseline, Hansen's ``cma`` on the same theta in normalised coordinates
  z = (theta - theta_demo) / scale, x0 = 0, sigma0 = initial_spread (so its initial spread
  matches RWR's isotropic one; CMA-ES adapts its own shape), minimising 1 - r.  Rollout 0 is
  the demonstration too, recorded but not told to CMA; the last generation is cut at the
  budget.  Its state is saved as the fitness values of the generations told so far:
  ``load_state_dict`` rebuilds the strategy from the seed and replays them, and checks that
  the replay proposes the very policies on record.

Every random number is drawn here, from the run's own ``SeedSequence``, never in the workers.
"""

from __future__ import annotations

import abc

import numpy as np

from stiffflop_learning import pipeline
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.rollouts.evaluators import Rollout
from stiffflop_learning.experiment.search.initial import initial_covariance
from stiffflop_learning.rwr import RWRSearch, RWRSettings
from stiffflop_learning.rwr_regression import reward_from_distances

__all__ = ["CMAES", "RWR", "ConditionedRWR", "Search", "make_search", "rwr_settings"]


class Search(abc.ABC):
    """Ask/tell search over policies (pycma ``OOOptimizer`` style)."""

    name = "search"

    @abc.abstractmethod
    def ask(self, number: int) -> list[np.ndarray]:
        """Up to ``number`` (>= 1) policies to evaluate next."""

    @abc.abstractmethod
    def tell(self, policies: list[np.ndarray], rollouts: list[Rollout]) -> None:
        """The outcomes of policies that ``ask`` proposed, in the order asked."""

    @abc.abstractmethod
    def state_dict(self) -> dict:
        """Everything needed to continue bit-identically, as plain data."""

    @abc.abstractmethod
    def load_state_dict(self, state: dict, history_policies: np.ndarray) -> None:
        """Continue from ``state_dict()``; ``history_policies`` are the policies on record."""


def rwr_settings(config: ExperimentConfig, demo: pipeline.Demonstration) -> RWRSettings:
    """The experiment's RWR hyper-parameters: ``config``'s, with its noise stds (in units of
    each policy dimension's natural scale) times ``demo.natural_scale`` (P,), and the initial
    policies' covariance of ``config.initial_shape`` (``initial.initial_covariance``)."""
    return RWRSettings(
        sigma0_policy=config.sigma0 * demo.natural_scale,
        initial_sigma=initial_covariance(demo, config),
        n_best=config.n_best,
        n_initial=config.n_initial,
        backtrack=config.rwr_backtrack,
        recovery=config.rwr_recovery,
        max_step=config.rwr_max_step,
        direction_step=config.rwr_direction_step,
        sigma0_goal=config.rwr_goal_ridge,
    )


class RWR(Search):
    """Reward-weighted regression, eq. (5) of the paper (module docstring)."""

    name = "rwr"

    def __init__(
        self, demo: pipeline.Demonstration, config: ExperimentConfig, seed, desired_goal=None
    ):
        goal = demo.goal if desired_goal is None else np.asarray(desired_goal, dtype=float)
        self.demo_policy = demo.policy.copy()
        self.fallback_goal = goal.copy()
        self.n_initial = config.n_initial
        self.search = RWRSearch(
            goal, rwr_settings(config, demo), initial_policy=demo.policy, seed=seed
        )
        self._asked = 0

    def ask(self, number: int) -> list[np.ndarray]:
        if self._asked == 0:  # rollout 0: the demonstration; then the random initial policies
            out = [self.demo_policy.copy()]
            out += [self.search.ask() for _ in range(min(self.n_initial, number) - 1)]
        else:  # the rest of the initial batch, then one per iteration
            n_new = max(1, self.n_initial - self.search.n_samples)
            out = [self.search.ask() for _ in range(min(n_new, number))]
        self._asked += len(out)
        return out

    def tell(self, policies, rollouts) -> None:
        for policy, rollout in zip(policies, rollouts, strict=True):
            goal = rollout.goal if np.all(np.isfinite(rollout.goal)) else self.fallback_goal
            self.search.tell(policy, goal, rollout.reward)

    def state_dict(self) -> dict:
        return {"asked": self._asked, "search": self.search.state_dict()}

    def load_state_dict(self, state: dict, history_policies: np.ndarray) -> None:
        self.search = RWRSearch.from_state_dict(state["search"])
        self._asked = int(state["asked"])
        if not np.array_equal(self.search.policies, history_policies):
            raise ValueError("RWR checkpoint: the search's samples differ from the record")


class ConditionedRWR(RWR):
    """RWR for a new goal, started from a refined search's samples (``RWRSearch.for_goal``).

    Rollout 0 is the mean of the refined eq. (5) Gaussian conditioned on the new goal: the
    policy for it with no new rollout (or ``first``, where the source's own policy for the goal
    is more than that conditional mean: ``contextual.ContextualRWR.policy_for``).  Then one
    draw per iteration, as in ``RWR``, with the samples on record kept in the regression (they
    are not rollouts of this search, so ``ask``/``tell`` and the checkpoint count only the new
    ones).  ``tell`` and ``state_dict`` are
    RWR's; ``RWR.__init__`` is not run, as the search comes from ``source``.
    """

    name = "conditioned"

    def __init__(
        self, source: RWRSearch, desired_goal, delta: float, sigma0_goal, seed, first=None
    ):
        goal = np.asarray(desired_goal, dtype=float)
        # rollout 0 when given (a contextual policy's own answer for the goal), else the
        # refitted eq. (5) Gaussian's conditional mean
        self.first = None if first is None else np.asarray(first, dtype=float).copy()

        def reward(achieved: np.ndarray) -> float:
            return float(reward_from_distances(pipeline.goal_distances(achieved, goal), delta))

        self.fallback_goal = goal.copy()
        # no trust region: a refined search's kept goals lie within a fraction of a mm of its
        # goal, so a few of their std would stop the step to a goal mm away; the goal-block
        # ridge ``sigma0_goal`` bounds this extrapolation instead (docs/new_goals.md)
        self.search = source.for_goal(
            goal, reward, sigma0_goal=sigma0_goal, max_step=None, seed=seed
        )
        self.n_prior = source.n_samples
        self._asked = 0

    def ask(self, number: int) -> list[np.ndarray]:
        if self._asked == 0:  # the conditional mean, or the policy given for the goal
            out = [self.search.search_distribution()[0] if self.first is None else self.first]
        else:
            out = [self.search.ask()]
        self._asked += len(out)
        return out[:number]

    def load_state_dict(self, state: dict, history_policies: np.ndarray) -> None:
        self.search = RWRSearch.from_state_dict(state["search"], reward_fn=self.search.reward_fn)
        self._asked = int(state["asked"])
        if not np.array_equal(self.search.policies[self.n_prior :], history_policies):
            raise ValueError("conditioned RWR checkpoint: its samples differ from the record")


class _NormalSource:
    """randn(lam, N) for cma from a numpy Generator (never numpy's global RNG)."""

    def __init__(self, rng: np.random.Generator):
        self.rng = rng

    def __call__(self, *shape):
        return self.rng.standard_normal(shape)


class CMAES(Search):
    """CMA-ES baseline at the same budget, decoding and limits (module docstring)."""

    name = "cma"

    def __init__(self, demo: pipeline.Demonstration, config: ExperimentConfig, seed):
        self.centre, self.scale = demo.policy.copy(), demo.natural_scale.copy()
        self.initial_spread = config.initial_spread
        self.seed = seed
        self.es = self._strategy()
        self.generations: list[list[float]] = []  # 1 - r of every generation told
        self.pending: list[np.ndarray] = []  # the current generation, in z
        self.pending_f: list[float] = []  # 1 - r of its evaluated members
        self._asked = 0
        self._demo_told = False

    def _strategy(self):
        import cma

        options = {
            "randn": _NormalSource(np.random.default_rng(self.seed)),
            "seed": np.nan,  # cma: leave numpy's global RNG alone
            "verbose": -9,
            "verb_disp": 0,
            "verb_log": 0,
        }
        return cma.CMAEvolutionStrategy(np.zeros(self.centre.size), self.initial_spread, options)

    def ask(self, number: int) -> list[np.ndarray]:
        first = [self.centre.copy()] if self._asked == 0 else []  # rollout 0: the demonstration
        number -= len(first)
        chosen = []
        if number > 0:
            if not self.pending:
                self.pending = [np.asarray(z, dtype=float) for z in self.es.ask()]
                self.pending_f = []
            start = len(self.pending_f)
            chosen = self.pending[start : start + min(number, len(self.pending) - start)]
        out = first + [self.centre + z * self.scale for z in chosen]
        self._asked += len(out)
        return out

    def tell(self, policies, rollouts) -> None:
        rollouts = list(rollouts)
        if not self._demo_told and rollouts:  # the demonstration comes first: not told to CMA
            self._demo_told = True
            rollouts = rollouts[1:]
        for rollout in rollouts:
            self.pending_f.append(1.0 - rollout.reward)  # CMA minimises 1 - r
            if len(self.pending_f) == len(self.pending):
                self.es.tell(self.pending, self.pending_f)
                self.generations.append(self.pending_f)
                self.pending, self.pending_f = [], []

    def state_dict(self) -> dict:
        return {
            "asked": self._asked,
            "generations": [list(map(float, f)) for f in self.generations],
            "pending_f": list(map(float, self.pending_f)),
        }

    def load_state_dict(self, state: dict, history_policies: np.ndarray) -> None:
        self.es = self._strategy()
        self.generations, self.pending, self.pending_f = [], [], []
        proposed = [self.centre.copy()] if state["asked"] else []
        for f_values in state["generations"]:
            z = [np.asarray(v, dtype=float) for v in self.es.ask()]
            proposed += [self.centre + v * self.scale for v in z]
            self.es.tell(z, list(f_values))
            self.generations.append(list(f_values))
        if state["pending_f"]:
            self.pending = [np.asarray(v, dtype=float) for v in self.es.ask()]
            self.pending_f = list(state["pending_f"])
            proposed += [self.centre + v * self.scale for v in self.pending[: len(self.pending_f)]]
        self._asked = int(state["asked"])
        self._demo_told = self._asked > 0
        if len(proposed) != len(history_policies) or not np.array_equal(
            np.array(proposed), history_policies
        ):
            raise ValueError(
                "CMA-ES checkpoint: replaying its generations does not propose the policies on "
                "record (a different cma version?)"
            )


def make_search(method: str, demo: pipeline.Demonstration, config: ExperimentConfig, seed):
    return {"rwr": RWR, "cma": CMAES}[method](demo, config, seed)

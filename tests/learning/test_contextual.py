"""The contextual policy (``stiffflop_learning.contextual``) on a synthetic redundant map: goals
anywhere in the family at no new rollout, a state that resumes bit for bit, and the hand-over
to ``RWRSearch.for_goal`` that ``stiffflop new-goals`` uses."""

from __future__ import annotations

import numpy as np
import pytest

from stiffflop_learning.contextual import (
    EXPLORATIONS,
    ContextualRWR,
    ContextualSettings,
    GoalFamily,
)
from stiffflop_learning.rwr_regression import condition_on_goal, joint_gaussian

P = 12  # policy dims: a redundant map onto the 9-D goal
CENTRE = np.array([0.02, -0.09, 0.04, 0.017, -0.074, 0.078, 0.007, -0.067, 0.14])


def achieved(policies: np.ndarray) -> np.ndarray:
    """A smooth nonlinear, redundant policy -> goal map, m: a linear part and a 10 mm ripple
    whose period (0.6) is a few times the policies' spread over the family."""
    rng = np.random.default_rng(7)
    a = 0.05 * rng.standard_normal((9, P))
    p = np.atleast_2d(policies)
    return CENTRE + p @ a.T + 0.01 * np.sin(10.0 * p[:, :9])


def family() -> GoalFamily:
    return GoalFamily(CENTRE, 0.02)


def trained(budget: int, seed: int = 0, **settings) -> ContextualRWR:
    search = ContextualRWR(
        np.zeros(P),
        sigma0_policy=0.005,
        initial_sigma=0.02,
        settings=ContextualSettings(**settings),
        seed=seed,
    )
    goals = family()
    while search.asked < budget:
        size = search.settings.n_initial if search.in_initial_phase else 20
        policies = search.ask(goals.draw(search.rng, size))
        search.tell(policies, achieved(policies))
    return search


def held_out_error_mm(policy, n: int = 30) -> float:
    """Mean tip distance (mm) on held-out goals of ``policy`` (goals -> policies)."""
    test = family().draw(np.random.default_rng(123), n)
    reached = achieved(policy(test))
    return float(1e3 * np.linalg.norm((reached - test).reshape(-1, 3, 3), axis=-1).mean())


def test_the_family_moves_the_three_tips_together_within_the_radius():
    goals = family().draw(np.random.default_rng(0), 4000)
    shift = (goals - CENTRE).reshape(-1, 3, 3)
    assert np.allclose(shift, shift[:, :1], atol=1e-15)  # one displacement for the three tips
    length = np.linalg.norm(shift[:, 0], axis=1)
    assert length.max() <= 0.02
    # uniform in the ball: P(|u| <= r/2) = 1/8 (4000 draws: std 0.005)
    assert abs((length <= 0.01).mean() - 0.125) < 0.02
    assert np.all(np.abs(shift[:, 0].mean(axis=0)) < 1e-3)  # no preferred direction


@pytest.mark.parametrize("radius", [0.0, -0.01, float("nan"), float("inf")])
def test_a_family_without_a_positive_radius_is_refused(radius):
    with pytest.raises(ValueError, match="radius"):
        GoalFamily(CENTRE, radius)


def test_goals_across_the_family_are_reached_at_no_new_rollout():
    imitation_mm = held_out_error_mm(lambda goals: np.zeros((len(goals), P)))
    start = held_out_error_mm(trained(30).policies_for)  # the initial samples only
    after = held_out_error_mm(trained(600).policies_for)
    # measured: the imitation 14.7 mm; seeds 0 (this one), 1, 2: 30 samples 8.66, 8.85,
    # 8.04 mm, 600 samples 0.31, 0.46, 0.52 mm
    assert imitation_mm > 10.0
    assert after < 0.4 * start and after < 1.0


def test_the_step_limit_keeps_the_samples_from_jumping_outwards():
    search = trained(30)
    far = CENTRE + np.tile([0.02, 0.0, 0.0], 3)
    mean, _ = search.policy_for(far, max_goal_step=0.002)
    free, _ = search.policy_for(far)
    # the limited step is a fraction of the free one (the goal is 20 mm out, the limit 2 mm)
    base = search.policy_for(search.goals.mean(axis=0))[0]
    assert np.linalg.norm(mean - base) < 0.5 * np.linalg.norm(free - base)


def test_the_policy_step_stays_within_its_bound():
    free, bounded = trained(60, max_policy_step=None), trained(60, max_policy_step=2.0)
    far = CENTRE + np.tile([0.0, 0.02, 0.0], 3)

    def length(search):  # of the conditional mean's step, in std of the fitted policies
        mu, sigma = joint_gaussian(
            search.goals,
            search.policies,
            search.rewards_for(far),
            n_best=search.settings.n_best,
            sigma0_goal=np.eye(9) * search.settings.sigma0_goal**2,
            sigma0_policy=search.sigma0_policy,
        )
        move = search.policy_for(far)[0] - mu[9:]
        return float(np.sqrt(move @ np.linalg.solve(sigma[9:, 9:], move)))

    assert length(free) > 2.0  # the bound has something to cut
    assert length(bounded) <= 2.0 + 1e-9


def test_the_state_resumes_bit_for_bit():
    search = trained(90, seed=3, max_policy_step=3.0)
    resumed = ContextualRWR.from_state_dict(search.state_dict())
    goals = family().draw(np.random.default_rng(5), 10)
    assert np.array_equal(search.ask(goals), resumed.ask(goals))
    assert np.array_equal(search.policies_for(goals[:3]), resumed.policies_for(goals[:3]))


def test_for_goal_on_the_handed_over_samples_is_the_contextual_policy():
    search = trained(120, max_policy_step=None)  # RWRSearch has no policy-step bound
    goal = family().draw(np.random.default_rng(9), 1)[0]
    s = search.settings

    def reward(g):
        return float(np.mean(np.exp(-s.delta * np.linalg.norm((g - goal).reshape(3, 3), axis=1))))

    held = search.as_rwr_search().for_goal(goal, reward, sigma0_goal=s.sigma0_goal, max_step=None)
    mean, cov = held.search_distribution()
    want_mean, want_cov = search.policy_for(goal)
    assert np.allclose(mean, want_mean, rtol=0, atol=1e-12)
    assert np.allclose(cov, want_cov, rtol=0, atol=1e-12)
    # and it is eq. (5)'s conditional, not something else of the same shape
    mu, sigma = held.joint_gaussian()
    assert np.allclose(condition_on_goal(mu, sigma, goal)[0], want_mean, rtol=0, atol=1e-12)


@pytest.mark.parametrize("exploration", EXPLORATIONS)
def test_each_exploration_draws_its_spread_around_the_goal_s_conditional_mean(exploration):
    search = trained(60, exploration=exploration)
    goal = family().draw(np.random.default_rng(4), 1)[0]
    mean, cov = search.policy_for(goal, max_goal_step=search.settings.max_goal_step)
    n = 3000
    drawn = search.ask(np.tile(goal, (n, 1)))  # the samples do not change between draws
    want = np.full(P, 0.02**2) if exploration == "initial" else np.diag(cov)
    # the mean to 4 standard errors, each coordinate's variance to 15 % (3000 draws: 2.6 %)
    assert np.all(np.abs(drawn.mean(axis=0) - mean) < 4.0 * np.sqrt(want / n))
    assert np.allclose(drawn.var(axis=0), want, rtol=0.15, atol=0)
    # the two spreads differ: the conditional one is not the initial one
    assert not np.allclose(np.diag(cov), 0.02**2, rtol=0.5, atol=0)


def test_a_state_written_before_exploration_was_a_setting_resumes_as_it_ran():
    search = trained(60, seed=2, exploration="conditional")
    state = search.state_dict()
    del state["exploration"]  # as a state of 2026-12-23 and before was written
    resumed = ContextualRWR.from_state_dict(state)
    assert resumed.settings.exploration == "conditional"
    goals = family().draw(np.random.default_rng(6), 5)
    assert np.array_equal(search.ask(goals), resumed.ask(goals))


@pytest.mark.parametrize(
    "field, value",
    [
        ("exploration", "wide"),
        ("delta", 0.0),
        ("sigma0_goal", -1e-3),
        ("max_goal_step", 0.0),
        ("max_policy_step", -1.0),
        ("n_best", 1),
    ],
)
def test_bad_settings_are_refused_with_their_name(field, value):
    with pytest.raises(ValueError, match=field):
        ContextualSettings(**{field: value})

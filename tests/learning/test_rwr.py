"""Reward-weighted regression search (eq. 5): convergence, monotone best, determinism, resume."""

from __future__ import annotations

import pickle
import re

import numpy as np
import pytest

from stiffflop_learning.rwr import RWRSearch, RWRSettings
from stiffflop_learning.rwr_regression import default_n_best, reward_from_distances

POLICY_DIM, GOAL_DIM, DELTA = 6, 3, 3.0


def make_problem(seed: int = 1000):
    """goal = A p + b + 0.1 sin(p[:3]) (linear plus a mild nonlinearity), reachable g*."""
    rng = np.random.default_rng(seed)
    matrix = rng.normal(size=(GOAL_DIM, POLICY_DIM)) / np.sqrt(POLICY_DIM)
    offset = rng.normal(size=GOAL_DIM) * 0.5

    def achieved_goal(policy: np.ndarray) -> np.ndarray:
        return matrix @ policy + offset + 0.1 * np.sin(policy[:GOAL_DIM])

    desired = achieved_goal(rng.normal(size=POLICY_DIM) * 1.5)
    return achieved_goal, desired


def reward_of(goal: np.ndarray, desired: np.ndarray) -> float:
    return float(reward_from_distances(np.abs(goal - desired), DELTA))


def new_search(
    desired: np.ndarray, seed: int, *, constraint=None, feasible=None, reward_fn=None, **settings
) -> RWRSearch:
    """The synthetic problem's search; ``settings`` are ``RWRSettings`` fields over these."""
    return RWRSearch(
        desired,
        RWRSettings(sigma0_policy=0.02, initial_sigma=1.0, **settings),  # initial: N(0, I)
        initial_policy=np.zeros(POLICY_DIM),
        constraint=constraint,
        feasible=feasible,
        reward_fn=reward_fn,
        seed=seed,
    )


def run(search: RWRSearch, achieved_goal, desired, n_trials: int) -> None:
    for _ in range(n_trials):
        policy = search.ask()
        goal = achieved_goal(policy)
        search.tell(policy, goal, reward_of(goal, desired))


@pytest.mark.parametrize("seed", range(5))
def test_search_reaches_high_reward_within_60_iterations(seed):
    achieved_goal, desired = make_problem()
    search = new_search(desired, seed)
    run(search, achieved_goal, desired, 20)  # the initial random policies
    initial_best = search.best[2]
    iterations = None
    for iteration in range(1, 61):  # one new policy per iteration
        run(search, achieved_goal, desired, 1)
        if search.best[2] > 0.95:
            iterations = iteration
            break
    # measured for seeds 0-4: initial best 0.37-0.58, r > 0.95 after 2-4 iterations,
    # best after 60 iterations 0.980-0.993 (over 200 problem draws: 0 fail, slowest 47)
    assert initial_best < 0.7
    assert iterations is not None and iterations <= 60


def test_best_reward_so_far_never_decreases():
    achieved_goal, desired = make_problem(1001)
    search = new_search(desired, 0)
    run(search, achieved_goal, desired, 60)
    history = search.best_reward_history()
    assert np.all(np.diff(history) >= 0)
    np.testing.assert_array_equal(history, np.maximum.accumulate(search.rewards))
    assert search.best[2] == history[-1]


def test_same_seed_gives_bit_identical_search():
    achieved_goal, desired = make_problem(1002)
    first, second = new_search(desired, 7), new_search(desired, 7)
    run(first, achieved_goal, desired, 40)
    run(second, achieved_goal, desired, 40)
    assert np.array_equal(first.policies, second.policies)


def test_resume_from_state_dict_continues_bit_identically():
    achieved_goal, desired = make_problem(1003)
    original = new_search(desired, 3)
    run(original, achieved_goal, desired, 30)
    state = pickle.loads(pickle.dumps(original.state_dict()))
    resumed = RWRSearch.from_state_dict(state)
    run(original, achieved_goal, desired, 20)
    run(resumed, achieved_goal, desired, 20)
    assert np.array_equal(original.policies, resumed.policies)
    assert np.array_equal(original.rewards, resumed.rewards)


def test_a_search_made_from_another_ones_settings_draws_the_same_policies():
    achieved_goal, desired = make_problem(1005)
    first = new_search(desired, 4)
    second = RWRSearch(desired, first.settings, initial_policy=np.zeros(POLICY_DIM), seed=4)
    run(first, achieved_goal, desired, 30)
    run(second, achieved_goal, desired, 30)
    assert np.array_equal(first.policies, second.policies)
    assert first.settings.recovery == 0.5**-0.5 and first.settings.n_best == 6  # resolved


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("n_best", 0, "n_best=0; must be an int >= 1"),
        ("n_initial", -1, "n_initial=-1; must be an int >= 0"),
        ("max_resample", 1.5, "max_resample=1.5; must be an int >= 0"),
        ("backtrack", 0.0, "backtrack=0.0; allowed 0 < backtrack <= 1"),
        ("recovery", 0.5, "recovery=0.5; allowed: a finite factor >= 1"),
        ("max_step", np.inf, "max_step=inf; allowed: None or a finite value > 0"),
    ],
)
def test_settings_refuse_a_bad_value_in_one_line(field, value, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        RWRSettings(sigma0_policy=0.01, **{field: value})


def test_constraint_holds_for_every_asked_policy():
    achieved_goal, desired = make_problem(1004)
    search = new_search(desired, 0, constraint=lambda p: np.clip(p, -0.5, 0.5))
    for _ in range(60):
        policy = search.ask()
        assert np.all(np.abs(policy) <= 0.5)
        goal = achieved_goal(policy)
        search.tell(policy, goal, reward_of(goal, desired))


def test_feasibility_resampling_then_projection():
    inside = lambda p: bool(np.linalg.norm(p) <= 1.0)  # noqa: E731
    project = lambda p: p / max(1.0, np.linalg.norm(p))  # noqa: E731
    search = new_search(np.zeros(GOAL_DIM), 0, feasible=inside, constraint=project)
    # on the boundary to round-off: |p| may be 1 + 1 ulp, depending on the CPU's last bits
    norms = [np.linalg.norm(search.ask()) for _ in range(50)]
    assert max(norms) <= 1.0 + 4 * np.finfo(float).eps
    assert min(norms) < 1.0  # some draws were inside already and kept as drawn
    strict = new_search(np.zeros(GOAL_DIM), 0, feasible=lambda p: False, max_resample=3)
    with pytest.raises(RuntimeError, match="no feasible policy in 4 draws"):
        strict.ask()


def test_a_projection_one_ulp_outside_a_strict_check_is_returned_as_projected():
    # the round-off a projection onto a boundary has on some CPU, made deterministic here: the
    # projected point is 1 ulp outside the strict unit ball; ask must not call that infeasible
    outside_by_an_ulp = lambda p: np.nextafter(p / np.linalg.norm(p), 2 * p)  # noqa: E731
    inside = lambda p: bool(np.linalg.norm(p) <= 1.0)  # noqa: E731
    search = new_search(
        np.zeros(GOAL_DIM), 0, feasible=lambda p: False, constraint=outside_by_an_ulp
    )
    assert not inside(outside_by_an_ulp(np.ones(POLICY_DIM)))
    policy = search.ask()
    np.testing.assert_allclose(np.linalg.norm(policy), 1.0, rtol=1e-15)


def test_regression_targets_the_desired_goal_on_linear_data():
    rng = np.random.default_rng(5)
    matrix, offset = rng.normal(size=(GOAL_DIM, POLICY_DIM)), rng.normal(size=GOAL_DIM)
    desired = np.array([0.3, -0.2, 0.1])
    settings = RWRSettings(sigma0_policy=np.full(6, 0.01), n_initial=0, backtrack=1.0)
    search = RWRSearch(desired, settings, seed=0)
    for policy in rng.normal(size=(12, POLICY_DIM)):
        search.tell(policy, matrix @ policy + offset, 1.0)
    mean, cov = search.search_distribution()
    np.testing.assert_allclose(matrix @ mean + offset, desired, atol=1e-9)
    assert np.all(np.linalg.eigvalsh(cov - search.sigma0_policy) >= -1e-12)  # cov >= Sigma0


def test_misses_shrink_the_regression_step():
    rng = np.random.default_rng(6)
    desired = np.array([5.0, 5.0, 5.0])
    plain = RWRSearch(desired, RWRSettings(sigma0_policy=np.full(6, 0.01), n_initial=0), seed=0)
    for reward, policy in enumerate(rng.normal(size=(6, POLICY_DIM)), start=1):
        plain.tell(policy, policy[:GOAL_DIM], float(reward))  # each one enters the best M
    full_step_mean, _ = plain.search_distribution()
    kept_mean = plain.policies.T @ np.arange(1, 7) / 21.0  # reward-weighted mean mu_p
    for _ in range(2):
        plain.tell(np.zeros(6), np.zeros(3), 0.0)  # two misses
    mean, _ = plain.search_distribution()
    np.testing.assert_allclose(mean - kept_mean, 0.25 * (full_step_mean - kept_mean), atol=1e-12)


def test_initial_phase_draws_from_the_initial_distribution():
    search = new_search(np.zeros(GOAL_DIM), 0, n_initial=5)
    mean, cov = search.search_distribution()
    np.testing.assert_array_equal(mean, np.zeros(POLICY_DIM))
    np.testing.assert_array_equal(cov, np.eye(POLICY_DIM))


def test_default_number_of_kept_samples():
    assert default_n_best(1) == 5 and default_n_best(3) == 6 and default_n_best(9) == 18
    assert new_search(np.zeros(GOAL_DIM), 0).n_best == 6


def test_reward_from_distances_is_the_mean_of_exponentials():
    distances = np.array([[0.0, 0.0, 0.0], [0.1, 0.2, 0.3]])
    rewards = reward_from_distances(distances, 2.0)
    expected = np.mean(np.exp(-2.0 * distances[1]))
    np.testing.assert_allclose(rewards, [1.0, expected], rtol=1e-15)


def test_reward_from_distances_rejects_bad_input():
    with pytest.raises(ValueError, match=">= 0"):
        reward_from_distances(np.array([-0.1, 0.2]), 1.0)
    with pytest.raises(ValueError, match="delta=0"):
        reward_from_distances(np.array([0.1]), 0.0)


def test_tell_rejects_wrong_shapes_and_negative_rewards():
    search = new_search(np.zeros(GOAL_DIM), 0)
    with pytest.raises(ValueError, match=r"policy must have shape \(6,\)"):
        search.tell(np.zeros(5), np.zeros(3), 1.0)
    with pytest.raises(ValueError, match=r"goal must have shape \(3,\)"):
        search.tell(np.zeros(6), np.zeros(2), 1.0)
    with pytest.raises(ValueError, match="must be >= 0"):
        search.tell(np.zeros(6), np.zeros(3), -1.0)


def test_reward_fn_is_used_when_no_reward_is_told():
    desired = np.ones(GOAL_DIM)
    search = new_search(desired, 0, reward_fn=lambda g: reward_of(g, desired))
    search.tell(np.zeros(6), desired, None)
    assert search.best[2] == 1.0


def test_ask_without_samples_or_initial_policy_is_an_error():
    search = RWRSearch(np.zeros(3), RWRSettings(sigma0_policy=np.full(6, 0.1)), seed=0)
    with pytest.raises(ValueError, match="tell at least one sample"):
        search.ask()


def test_a_sample_worse_than_all_kept_is_a_miss_even_while_the_kept_set_fills():
    rng = np.random.default_rng(8)
    settings = RWRSettings(sigma0_policy=np.full(6, 0.01), n_best=20, n_initial=0)
    search = RWRSearch(np.ones(3), settings, seed=0)
    for reward, policy in enumerate(rng.normal(size=(6, POLICY_DIM)), start=1):
        search.tell(policy, policy[:GOAL_DIM], float(reward))  # each a new best: entries
    assert search.state_dict()["step_scale"] == 1.0
    search.tell(np.zeros(6), np.zeros(3), 0.5)  # below all six kept, though 7 < M = 20
    assert search.state_dict()["step_scale"] == pytest.approx(0.5)
    search.tell(np.ones(6), np.ones(3), 10.0)  # an entry grows the step by 0.5**-0.5 only
    assert search.state_dict()["step_scale"] == pytest.approx(0.5**0.5)
    search.tell(np.ones(6), np.ones(3), 11.0)
    search.tell(np.ones(6), np.ones(3), 12.0)
    assert search.state_dict()["step_scale"] == 1.0  # capped at a full step


def test_max_step_limits_the_goal_step_of_the_regression():
    rng = np.random.default_rng(9)
    matrix, offset = rng.normal(size=(GOAL_DIM, POLICY_DIM)), rng.normal(size=GOAL_DIM)
    policies = rng.normal(size=(12, POLICY_DIM))
    means = {}
    for max_step in (None, 1e9, 1e-9):
        settings = RWRSettings(
            sigma0_policy=np.full(6, 0.01),
            n_best=12,  # all samples kept: mu_p is their mean
            n_initial=0,
            max_step=max_step,
        )
        search = RWRSearch(offset + 10.0, settings, seed=0)  # far outside the samples' goals
        for policy in policies:
            search.tell(policy, matrix @ policy + offset, 1.0)
        means[max_step] = search.search_distribution()[0]
    np.testing.assert_allclose(means[1e9], means[None], atol=1e-12)  # a loose limit: no change
    np.testing.assert_allclose(means[1e-9], policies.mean(axis=0), atol=1e-6)  # no step at all
    with pytest.raises(ValueError, match="max_step"):
        RWRSettings(sigma0_policy=np.full(6, 0.01), max_step=0.0)


def _first_regression_mean(desired, policies, goals, **settings) -> np.ndarray:
    """The first regression's mean after telling ``policies`` and their ``goals``, all kept
    (mu is their mean) at equal rewards (no step factor), in the ball of 4 std."""
    settings = RWRSettings(
        sigma0_policy=np.full(POLICY_DIM, 0.01),
        n_best=len(policies),
        n_initial=0,
        backtrack=1.0,
        max_step=4.0,
        **settings,
    )
    search = RWRSearch(desired, settings, seed=0)
    for policy, goal in zip(policies, goals, strict=True):
        search.tell(policy, goal, 1.0)
    return search.search_distribution()[0]


def test_a_goal_ridge_keeps_a_barely_spanned_direction_from_shortening_the_step():
    """The physics' planar bend, in miniature (rwr_regression, "Goal block"): two goal
    components the policies move by ~1 mm, a third they move by 0.9 um and that misses the goal
    by 30 um (34 of its std).  Without a ridge that direction takes the trust region's length and
    the step towards the other two is cut to a ninth; under a 10 um ridge it is not."""
    rng = np.random.default_rng(11)
    policies = rng.normal(size=(12, POLICY_DIM))
    matrix = 1e-3 * rng.normal(size=(2, POLICY_DIM))
    goals = np.column_stack([policies @ matrix.T, 3e-5 + 2e-6 * policies[:, 5]])
    spread = goals[:, :2].std(axis=0)
    desired = np.append(goals[:, :2].mean(axis=0) + 1.5 * spread, 0.0)
    reached = {}
    for ridge in (0.0, 1e-5):
        mean = _first_regression_mean(desired, policies, goals, sigma0_goal=ridge)
        needed = desired[:2] - goals[:, :2].mean(axis=0)
        reached[ridge] = (matrix @ mean - goals[:, :2].mean(axis=0)) / needed
    assert np.all(reached[0.0] < 0.2)  # cut to 0.11 of the in-plane step by the third one
    np.testing.assert_allclose(reached[1e-5], 1.0, atol=1e-3)  # the whole in-plane step


def test_the_cap_per_direction_keeps_a_thin_direction_from_shortening_the_others():
    """Two goal components of principal spreads 1e-3 and 1e-5, the goal 1.5 and 40 of their std
    away: the ball of 4 std alone cuts the whole step to a tenth; capped first at 2 std per
    direction, the wide one takes its whole step and the thin one 2 of its 40 std."""
    rng = np.random.default_rng(12)
    policies = rng.normal(size=(12, POLICY_DIM))
    centre = policies[:, :2].mean(axis=0)
    r_factor = np.linalg.qr(policies[:, :2] - centre)[1]
    # a linear map whose goals are uncorrelated: their axes are the principal directions
    to_goal = np.linalg.inv(r_factor) @ np.diag([1e-3, 1e-5])

    def goal_of(policy):
        return (policy[..., :2] - centre) @ to_goal

    goals = goal_of(policies)
    spread = goals.std(axis=0)
    needed = np.array([1.5, 40.0]) * spread
    desired = goals.mean(axis=0) + needed
    reached = {}
    for direction_step in (None, 2.0):
        mean = _first_regression_mean(desired, policies, goals, direction_step=direction_step)
        reached[direction_step] = (goal_of(mean) - goals.mean(axis=0)) / needed
    np.testing.assert_allclose(reached[None], 4.0 / np.hypot(1.5, 40.0), rtol=1e-6)
    np.testing.assert_allclose(reached[2.0], [1.0, 2.0 / 40.0], rtol=1e-6)
    with pytest.raises(ValueError, match="direction_step=0.0"):
        RWRSettings(sigma0_policy=np.full(6, 0.01), direction_step=0.0)

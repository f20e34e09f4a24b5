"""New goals from a refined RWR search (eq. 5 conditioned on goals it was not refined for)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from stiffflop_learning import rwr, rwr_regression
from stiffflop_learning.experiment import ExperimentConfig, ReproduceOptions, reproduce
from stiffflop_learning.experiment.search.history import load_rwr_search
from stiffflop_learning.experiment.search.search import ConditionedRWR
from stiffflop_learning.experiment.studies.new_goals import (
    NewGoalsSettings,
    measure_new_goals,
    octopus_goal_variants,
    read_goals,
    write_goals,
)
from stiffflop_learning.experiment.task import demonstration
from stiffflop_sim.errors import UserInputError

G, P = 9, 36


def random_joint(seed: int):
    """A random well-conditioned SPD covariance of [g; p] and its mean."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(G + P, G + P))
    return rng.normal(size=G + P), a @ a.T / (G + P) + 0.5 * np.eye(G + P)


@pytest.mark.parametrize("seed", range(3))
def test_conditioning_equals_the_schur_complement_and_the_precision_form(seed):
    mu, sigma = random_joint(seed)
    goal = np.random.default_rng(seed + 10).normal(size=G)
    mean, cov = rwr_regression.condition_on_goal(mu, sigma, goal)
    s_gg, s_pg, s_pp = sigma[:G, :G], sigma[G:, :G], sigma[G:, G:]
    # Schur complement, solved directly
    schur_mean = mu[G:] + s_pg @ np.linalg.solve(s_gg, goal - mu[:G])
    schur_cov = s_pp - s_pg @ np.linalg.solve(s_gg, s_pg.T)
    # the same from the precision matrix: cov = (Lambda_pp)^-1, mean = mu_p - cov Lambda_pg dg
    precision = np.linalg.inv(sigma)
    prec_cov = np.linalg.inv(precision[G:, G:])
    prec_mean = mu[G:] - prec_cov @ precision[G:, :G] @ (goal - mu[:G])
    for reference_mean, reference_cov in ((schur_mean, schur_cov), (prec_mean, prec_cov)):
        assert np.max(np.abs(mean - reference_mean)) < 1e-12
        assert np.max(np.abs(cov - reference_cov)) < 1e-12


def test_joint_gaussian_is_the_reward_weighted_fit_of_the_best_m():
    rng = np.random.default_rng(3)
    goals, policies, rewards = rng.normal(size=(40, G)), rng.normal(size=(40, P)), rng.random(40)
    s0g, s0p = 0.01 * np.eye(G), 0.02 * np.eye(P)
    mu, sigma = rwr_regression.joint_gaussian(
        goals, policies, rewards, n_best=25, sigma0_goal=s0g, sigma0_policy=s0p
    )
    best = np.argsort(rewards)[::-1][:25]
    zeta = np.hstack([goals, policies])[best]
    expected = np.cov(zeta.T, aweights=rewards[best], bias=True)
    expected[:G, :G] += s0g
    expected[G:, G:] += s0p
    assert np.allclose(mu, np.average(zeta, axis=0, weights=rewards[best]), atol=1e-14)
    assert np.max(np.abs(sigma - expected)) < 1e-12


def test_for_goal_rescores_the_samples_and_conditions_on_the_new_goal():
    rng = np.random.default_rng(4)
    old = rwr.RWRSearch(np.zeros(G), rwr.RWRSettings(sigma0_policy=0.02 * np.ones(P)), seed=0)
    for _ in range(30):
        old.tell(rng.normal(size=P), rng.normal(size=G), float(rng.random()))
    new_goal = np.full(G, 0.5)

    def reward(g):
        return float(rwr_regression.reward_from_distances(np.abs(g - new_goal), 3.0))

    new = old.for_goal(new_goal, reward, sigma0_goal=0.1, seed=1)
    assert np.array_equal(new.policies, old.policies) and np.array_equal(new.goals, old.goals)
    assert np.allclose(new.rewards, [reward(g) for g in old.goals], rtol=0, atol=0)
    mu, sigma = rwr_regression.joint_gaussian(
        old.goals,
        old.policies,
        new.rewards,
        n_best=new.n_best,
        sigma0_goal=0.01 * np.eye(G),
        sigma0_policy=old.sigma0_policy,
    )
    mean, cov = rwr_regression.condition_on_goal(mu, sigma, new_goal)
    got_mean, got_cov = new.search_distribution()
    assert np.max(np.abs(got_mean - mean)) < 1e-12 and np.max(np.abs(got_cov - cov)) < 1e-12
    assert old.desired_goal.tolist() == [0.0] * G  # the refined search is left as it was


def test_for_goal_keeps_the_trust_region_unless_told_and_the_conditioned_search_has_none():
    old = rwr.RWRSearch(np.zeros(G), rwr.RWRSettings(sigma0_policy=0.02 * np.ones(P), max_step=4.0))
    old.tell(np.zeros(P), np.zeros(G), 1.0)
    assert old.for_goal(np.ones(G), lambda g: 1.0).max_step == 4.0
    assert old.for_goal(np.ones(G), lambda g: 1.0, max_step=None).max_step is None
    assert ConditionedRWR(old, np.ones(G), 100.0, 0.001, 0).search.max_step is None


# ---- the experiment on the kinematic evaluator (the paper's setting) ------------------------
@pytest.fixture(scope="module")
def refined(tmp_path_factory):
    """A finished kinematic `stiffflop reproduce` folder (2 runs of the default 80 iterations)
    and the goals file of the octopus goal's variants."""
    folder = tmp_path_factory.mktemp("refined")
    config = ExperimentConfig(evaluator="kinematic", runs=2)
    reproduce(config, folder / "source", ReproduceOptions(workers=1, video=None, progress=False))
    names, goals = octopus_goal_variants(demonstration(config).goal)
    write_goals(folder / "goals.npz", goals, names)
    return folder


@pytest.mark.parametrize("run", [0, 1])
def test_conditioning_beats_a_fresh_start_at_an_equal_budget(refined, run, tmp_path):
    settings = NewGoalsSettings(run=run, seed=run)
    goals = refined / "goals.npz"
    report = measure_new_goals(refined / "source", goals, tmp_path / "out", settings)
    rows = report["goals"]
    assert len(rows) == 5 and all(r["conditioned"]["rollouts"] == 11 for r in rows)
    assert all(r["fresh_equal_budget"]["rollouts"] == 11 for r in rows)
    cond = np.array([r["conditioned"]["mean_distance_mm"] for r in rows])
    fresh = np.array([r["fresh_equal_budget"]["mean_distance_mm"] for r in rows])
    zero = np.array([r["zero_rollouts"]["mean_distance_mm"] for r in rows])
    imitation = np.array([r["imitation"]["mean_distance_mm"] for r in rows])
    assert cond.mean() < 0.8 * fresh.mean()  # measured: 0.22-0.67 (4 runs x 2 seeds)
    assert np.sum(cond < fresh) >= 4  # measured: 5/5 in 7 of 8 runs, 4/5 in one
    # with no new rollout, closer than the imitation: on average, and on 4 of 5 goals at least
    # (measured from trust-region sources, 32 kinematic cases: 31 of 32; the exception is the
    # 5 mm shift of run 1, 5.68 against 5.23 mm, a near tie since the refined policy itself is
    # about 5 mm from a goal shifted 5 mm; docs/new_goals.md)
    assert zero.mean() < imitation.mean() and np.sum(zero < imitation) >= 4


def test_a_resumed_measurement_keeps_the_finished_goals(refined, tmp_path):
    goals = tmp_path / "two.npz"
    names, all_goals = read_goals(refined / "goals.npz", 1.0)
    write_goals(goals, all_goals[:2], names[:2])
    two = NewGoalsSettings(iterations=2)
    first = measure_new_goals(refined / "source", goals, tmp_path / "out", two)
    finished = tmp_path / "out" / "goals" / "000.json"
    stamp = finished.stat().st_mtime_ns
    again = measure_new_goals(refined / "source", goals, tmp_path / "out", two, resume=True)
    assert again == first and finished.stat().st_mtime_ns == stamp
    assert json.loads((tmp_path / "out" / "report.json").read_text()) == first
    with pytest.raises(UserInputError, match="not empty"):
        measure_new_goals(refined / "source", goals, tmp_path / "out", two)


def test_conditioned_search_state_round_trips(refined):
    source = load_rwr_search(refined / "source", 0)
    goal = source.goals[0] + 0.002
    a = ConditionedRWR(source, goal, 100.0, 1e-3, np.random.SeedSequence(5))
    b = ConditionedRWR(source, goal, 100.0, 1e-3, np.random.SeedSequence(6))
    first = a.ask(1)[0]
    assert np.allclose(first, b.ask(1)[0], rtol=0, atol=0)  # the mean: no random draw
    b.load_state_dict(a.state_dict(), np.empty((0, source.policy_dim)))
    assert np.array_equal(a.ask(1)[0], b.ask(1)[0])


def test_goal_variants_are_the_shifts_and_rotations_asked_for():
    goal = demonstration(ExperimentConfig(evaluator="kinematic")).goal
    names, goals = octopus_goal_variants(goal, shifts_mm=(5, 20), angles_deg=(30,))
    tips, moved = goal.reshape(3, 3), goals.reshape(-1, 3, 3)
    assert len(names) == 3
    assert np.allclose(np.linalg.norm(moved[1] - tips, axis=-1), 0.020, atol=1e-15)
    assert np.allclose(moved[2][:, 2], tips[:, 2])  # about the base axis z
    angle = np.arctan2(moved[2][:, 1], moved[2][:, 0]) - np.arctan2(tips[:, 1], tips[:, 0])
    assert np.allclose(np.degrees(np.angle(np.exp(1j * angle))), 30.0)


@pytest.mark.parametrize(
    ("goals", "message"),
    [
        (np.zeros((2, 6)), r"shape \(2, 6\); allowed: \(n, 9\)"),
        (np.array([[np.nan] * 9, [0.0] * 9]), r"goals \[0\] are not finite"),
        (np.full((1, 9), 50.0), "from the base; allowed: at most"),  # mm, not m
        (np.array(["a"] * 9), "'goals' is not numeric"),
    ],
)
def test_bad_goals_files_are_refused_in_one_line(tmp_path, goals, message):
    np.savez(tmp_path / "bad.npz", goals=goals)
    with pytest.raises(UserInputError, match=message):
        read_goals(tmp_path / "bad.npz", 0.2)


def test_a_goals_file_without_goals_or_a_source_without_config_is_refused(tmp_path):
    np.savez(tmp_path / "bad.npz", tips=np.zeros((1, 9)))
    with pytest.raises(UserInputError, match="no array 'goals'"):
        read_goals(tmp_path / "bad.npz", 0.2)
    with pytest.raises(UserInputError, match="not a readable .npz"):
        read_goals(tmp_path / "missing.npz", 0.2)
    with pytest.raises(UserInputError, match="no config.json"):
        measure_new_goals(tmp_path, tmp_path / "bad.npz", tmp_path / "out")


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"iterations": -1}, "--iterations -1; must be an integer >= 0"),
        ({"iterations": True}, "--iterations True; must be an integer >= 0"),
        ({"goal_ridge": float("nan")}, "--goal-ridge-mm nan; must be finite and >= 0"),
    ],
)
def test_bad_settings_are_refused_when_made(settings, message):
    with pytest.raises(UserInputError, match=message):
        NewGoalsSettings(**settings)

"""The initial random policies spread along the directions that move the goal
(``experiment.search.initial``): what the covariance is, and what it does to the first
regression step on the paper's kinematic model."""

import json

import numpy as np
import pytest

from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.rollouts.evaluators import KinematicEvaluator, evaluate_policy
from stiffflop_learning.experiment.runner import ReproduceOptions, reproduce
from stiffflop_learning.experiment.search import initial
from stiffflop_learning.experiment.search.search import RWR, make_search
from stiffflop_sim.errors import UserInputError

KINEMATIC = ExperimentConfig(
    evaluator="kinematic", n_initial=20, rwr_max_step=None, rwr_direction_step=None
)


def natural(cov, demo, spread):
    return cov / np.outer(demo.natural_scale, demo.natural_scale) / spread**2


def test_the_goal_shaped_spread_keeps_the_total_variance_in_the_jacobians_row_space():
    demo = task.demonstration(KINEMATIC)
    jacobian = initial.goal_jacobian(demo)
    assert jacobian.shape == (9, demo.policy.size)
    sigma_z = natural(initial.initial_covariance(demo, KINEMATIC), demo, KINEMATIC.initial_spread)
    eig = np.linalg.eigvalsh(sigma_z)
    n, k = demo.policy.size, 9
    assert np.isclose(np.trace(sigma_z), n)  # the isotropic draw's total, redistributed
    np.testing.assert_allclose(eig[: n - k], initial.OFF_GOAL_STD**2, rtol=1e-9)
    np.testing.assert_allclose(eig[n - k :], (n - initial.OFF_GOAL_STD**2 * (n - k)) / k)
    # the goal moves along the large directions only: J Sigma_z J^T is J J^T times their weight
    weight = eig[-1]
    np.testing.assert_allclose(
        jacobian @ sigma_z @ jacobian.T, weight * jacobian @ jacobian.T, rtol=1e-9, atol=1e-12
    )
    iso = natural(
        initial.initial_covariance(demo, KINEMATIC.replace(initial_shape="isotropic")),
        demo,
        KINEMATIC.initial_spread,
    )
    np.testing.assert_allclose(iso, np.eye(n), rtol=1e-12)


def test_the_jacobian_is_the_kinematic_models_derivative():
    demo = task.demonstration(KINEMATIC)
    jacobian = initial.goal_jacobian(demo)
    evaluator = KinematicEvaluator(demo.goal, KINEMATIC)
    direction = np.random.default_rng(3).standard_normal(demo.policy.size)
    direction /= np.linalg.norm(direction)
    h = 1e-3  # natural-scale units: a central difference along a direction J was not built on

    def goal(theta):
        return evaluate_policy(theta, demo.decoder, evaluator).goal

    step = h * direction * demo.natural_scale
    central = (goal(demo.policy + step) - goal(demo.policy - step)) / (2 * h)
    np.testing.assert_allclose(jacobian @ direction, central, rtol=2e-3, atol=1e-6)


def test_the_searchs_initial_draws_follow_the_shape():
    demo = task.demonstration(KINEMATIC)
    search = make_search("rwr", demo, KINEMATIC, np.random.SeedSequence(0))
    np.testing.assert_array_equal(
        search.search.initial_cov, initial.initial_covariance(demo, KINEMATIC)
    )
    draws = np.array(search.ask(KINEMATIC.n_initial)[1:]) - demo.policy
    z = draws / demo.natural_scale
    directions = initial.goal_directions(initial.goal_jacobian(demo))
    inside = np.linalg.norm(z @ directions, axis=1)
    outside = np.linalg.norm(z - (z @ directions) @ directions.T, axis=1)
    # 9 directions of variance 3.73 against 27 of 0.09, times the spread 0.03: about 0.17
    # against 0.047 natural-scale units per draw (isotropic draws: 0.09 against 0.16)
    assert np.median(inside) > 2.5 * np.median(outside)


@pytest.mark.parametrize("seed", range(4))
def test_the_first_regression_step_is_gauss_newtons_where_the_draws_span_the_goals_directions(
    seed,
):
    """On CC kinematics from 20 initial policies, without a trust region: the first step of
    eq. (5) conditioned on the goal, from draws along the goal's directions, is about as long
    as one Gauss-Newton step of the exact Jacobian (0.46 natural-scale units) and leaves about
    its error (3.5 mm); from isotropic draws it is 1.6-2.5 times longer and leaves 4.8-14.5 mm.
    Measured over the runs' seeds 0-9 (docs/figure13.md): goal-shaped lengths 0.44-0.55
    (within 20 % of Gauss-Newton's), errors 1.6-4.5 mm (at most 1.27 times its); isotropic
    0.73-1.15 (at least 1.59 times) and 4.8-14.5 mm (at least 1.37 times)."""
    demo = task.demonstration(KINEMATIC)
    evaluator = KinematicEvaluator(demo.goal, KINEMATIC)

    def goal(theta):
        return evaluate_policy(theta, demo.decoder, evaluator).goal

    jacobian = initial.goal_jacobian(demo)
    newton = np.linalg.lstsq(jacobian, demo.goal - goal(demo.policy), rcond=None)[0]
    newton_error = np.linalg.norm(goal(demo.policy + newton * demo.natural_scale) - demo.goal)
    steps = {}
    for shape in ("goal", "isotropic"):
        config = KINEMATIC.replace(initial_shape=shape)
        search = RWR(demo, config, np.random.SeedSequence(0).spawn(10)[seed])  # run seed
        policies = search.ask(config.n_initial)
        search.tell(policies, [evaluate_policy(p, demo.decoder, evaluator) for p in policies])
        mean, _ = search.search.search_distribution()
        length = np.linalg.norm((mean - demo.policy) / demo.natural_scale)
        steps[shape] = (length, np.linalg.norm(goal(mean) - demo.goal))
    length, error = steps["goal"]
    assert abs(length - np.linalg.norm(newton)) < 0.25 * np.linalg.norm(newton)
    assert error < 1.4 * newton_error
    assert steps["isotropic"][0] > 1.4 * np.linalg.norm(newton)
    assert steps["isotropic"][1] > 1.3 * newton_error


def test_an_older_config_reads_as_isotropic_and_a_wrong_shape_is_refused(tmp_path):
    blob = KINEMATIC.to_json()
    del blob["initial_shape"]  # a config.json written before the setting
    assert ExperimentConfig.from_json(blob).initial_shape == "isotropic"
    with pytest.raises(UserInputError, match=r"initial_shape='round'; allowed: 'goal', 'iso"):
        ExperimentConfig(initial_shape="round")
    # a finished folder records the shape it ran with
    config = KINEMATIC.replace(runs=1, iterations=1)
    reproduce(config, tmp_path, ReproduceOptions(workers=1, video=None, progress=False))
    assert json.loads((tmp_path / "config.json").read_text())["initial_shape"] == "goal"

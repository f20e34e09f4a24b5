"""GMM <-> policy vector: layout, exact round trip, valid GMMs from any perturbed policy."""

from __future__ import annotations

import numpy as np
import pytest

from stiffflop_learning.gmm import GMM
from stiffflop_learning.policy import (
    DEFAULT_EIG_FLOOR,
    gmm_from_policy,
    policy_from_gmm,
    policy_slices,
)


def random_gmm(n_components: int = 3, dim: int = 6, seed: int = 0) -> GMM:
    rng = np.random.default_rng(seed)
    factors = rng.normal(size=(n_components, dim, dim))
    covariances = factors @ factors.transpose(0, 2, 1) / dim + 1e-3 * np.eye(dim)
    priors = rng.dirichlet(np.ones(n_components))
    return GMM.from_parameters(priors, rng.normal(size=(n_components, dim)), covariances)


def test_policy_has_36_dims_for_three_components_in_6d():
    theta, template = policy_from_gmm(random_gmm(3, 6))
    assert theta.shape == (36,)
    assert template.policy_dim == 36


def test_policy_holds_centres_and_scaled_main_axes():
    model = random_gmm(3, 6, seed=1)
    theta, _ = policy_from_gmm(model)
    for k in range(3):
        mu_slice, u_slice = policy_slices(3, 6, k)
        np.testing.assert_array_equal(theta[mu_slice], model.means[k])
        main_axis = theta[u_slice]
        top = np.linalg.eigvalsh(model.covariances[k])[-1]
        assert main_axis @ main_axis == pytest.approx(top, rel=1e-12)  # |u|^2 = lambda_1
        np.testing.assert_allclose(model.covariances[k] @ main_axis, top * main_axis, atol=1e-12)


def test_sign_convention_makes_the_largest_entry_positive():
    theta, _ = policy_from_gmm(random_gmm(3, 6, seed=2))
    for k in range(3):
        main_axis = theta[policy_slices(3, 6, k)[1]]
        assert main_axis[np.argmax(np.abs(main_axis))] > 0


def test_round_trip_reproduces_the_gmm():
    model = random_gmm(3, 6, seed=3)
    rebuilt = gmm_from_policy(*policy_from_gmm(model))
    np.testing.assert_allclose(rebuilt.covariances, model.covariances, atol=1e-10)
    np.testing.assert_allclose(rebuilt.means, model.means, atol=0)
    np.testing.assert_allclose(rebuilt.priors, model.priors, atol=1e-15)


def test_round_trip_of_a_fitted_gmm():
    data = np.random.default_rng(4).normal(size=(600, 6)) @ np.diag([1, 2, 0.5, 0.1, 1, 3])
    model = GMM(3, seed=0).fit(data)
    rebuilt = gmm_from_policy(*policy_from_gmm(model))
    np.testing.assert_allclose(rebuilt.covariances, model.covariances, atol=1e-10)


def test_perturbed_policies_always_give_positive_definite_covariances():
    model = random_gmm(3, 6, seed=5)
    theta, template = policy_from_gmm(model)
    rng = np.random.default_rng(6)
    for scale in (0.01, 0.3, 3.0):
        for _ in range(100):
            rebuilt = gmm_from_policy(theta + scale * rng.normal(size=theta.size), template)
            covs = rebuilt.covariances
            np.testing.assert_array_equal(covs, covs.transpose(0, 2, 1))
            assert np.all(np.linalg.eigvalsh(covs) >= DEFAULT_EIG_FLOOR * (1 - 1e-6))


def test_new_direction_becomes_an_eigenvector_with_eigenvalue_its_squared_length():
    model = random_gmm(3, 6, seed=7)
    theta, template = policy_from_gmm(model)
    new_axis = np.array([0.3, -1.2, 0.0, 0.5, 0.1, 0.0])
    theta[policy_slices(3, 6, 1)[1]] = new_axis
    cov = gmm_from_policy(theta, template).covariances[1]
    np.testing.assert_allclose(cov @ new_axis, (new_axis @ new_axis) * new_axis, atol=1e-12)


def test_zero_direction_still_gives_a_valid_gmm():
    theta, template = policy_from_gmm(random_gmm(2, 4, seed=8))
    theta[policy_slices(2, 4, 0)[1]] = 0.0
    rebuilt = gmm_from_policy(theta, template)
    assert np.all(np.linalg.eigvalsh(rebuilt.covariances[0]) >= DEFAULT_EIG_FLOOR * (1 - 1e-6))


def test_wrong_policy_length_is_rejected():
    _, template = policy_from_gmm(random_gmm(3, 6))
    with pytest.raises(ValueError, match=r"theta must have shape \(36,\)"):
        gmm_from_policy(np.zeros(35), template)


def test_non_finite_policy_is_rejected():
    theta, template = policy_from_gmm(random_gmm(3, 6))
    theta[4] = np.inf
    with pytest.raises(ValueError, match="non-finite"):
        gmm_from_policy(theta, template)

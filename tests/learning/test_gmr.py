"""Gaussian mixture regression (eq. 3): exact conditionals, Monte-Carlo moments, errors."""

from __future__ import annotations

import numpy as np
import pytest

from stiffflop_learning.gmm import GMM
from stiffflop_learning.gmr import condition, gmr


def random_spd(rng: np.random.Generator, dim: int) -> np.ndarray:
    factor = rng.normal(size=(dim, dim))
    return factor @ factor.T + 0.3 * np.eye(dim)


def two_component_2d() -> GMM:
    """x -> y mixture whose conditional is clearly bimodal near x = 0.5."""
    means = np.array([[0.0, 0.0], [1.0, 2.0]])
    covariances = np.array([[[0.3, 0.2], [0.2, 0.4]], [[0.3, -0.1], [-0.1, 0.2]]])
    return GMM.from_parameters(np.array([0.6, 0.4]), means, covariances)


@pytest.mark.parametrize("mode", ["total", "paper"])
def test_single_gaussian_equals_the_analytic_conditional(mode):
    rng = np.random.default_rng(0)
    mu, cov = rng.normal(size=5), random_spd(rng, 5)
    model = GMM.from_parameters(np.ones(1), mu[None], cov[None])
    in_dims, out_dims = [3, 0], [1, 4, 2]
    x_in = rng.normal(size=(7, 2))
    mean, out_cov = gmr(model, x_in, in_dims, out_dims, covariance=mode)
    s_ii = cov[np.ix_(in_dims, in_dims)]
    s_oi = cov[np.ix_(out_dims, in_dims)]
    expected_mean = mu[out_dims] + (x_in - mu[in_dims]) @ np.linalg.solve(s_ii, s_oi.T)
    expected_cov = cov[np.ix_(out_dims, out_dims)] - s_oi @ np.linalg.solve(s_ii, s_oi.T)
    np.testing.assert_allclose(mean, expected_mean, atol=1e-12)
    np.testing.assert_allclose(out_cov, np.broadcast_to(expected_cov, (7, 3, 3)), atol=1e-12)


def test_mixture_moments_match_monte_carlo_conditional():
    model = two_component_2d()
    samples = model.sample(400_000, seed=1)
    for x0 in (0.2, 0.5, 0.9):
        near = samples[np.abs(samples[:, 0] - x0) < 0.01, 1]  # y for x within the bin
        mean, cov = gmr(model, np.array([[x0]]), [0], [1])
        # measured: mean off by 0.004-0.019 (1.4 standard errors at most), variance within 2.1 %;
        # the paper's sum h^2 C would be 81-88 % too small here
        standard_error = near.std() / np.sqrt(near.size)
        assert near.size > 2000
        assert abs(mean[0, 0] - near.mean()) < 5 * standard_error + 2e-3
        assert cov[0, 0, 0] == pytest.approx(near.var(), rel=0.05)


def test_mean_is_a_convex_combination_of_component_conditionals():
    rng = np.random.default_rng(2)
    covs = np.stack([random_spd(rng, 4) for _ in range(3)])
    model = GMM.from_parameters(np.array([0.2, 0.5, 0.3]), rng.normal(size=(3, 4)) * 3, covs)
    x_in = rng.normal(size=(200, 2)) * 3
    mean, _ = gmr(model, x_in, [0, 1], [2, 3])
    singles = [GMM.from_parameters(np.ones(1), model.means[[k]], covs[[k]]) for k in range(3)]
    per_component = np.stack([gmr(g, x_in, [0, 1], [2, 3])[0] for g in singles])  # (K, N, Do)
    assert np.all(mean >= per_component.min(axis=0) - 1e-12)
    assert np.all(mean <= per_component.max(axis=0) + 1e-12)


def test_total_covariance_dominates_the_paper_covariance():
    model = two_component_2d()
    x_in = np.linspace(-1, 2, 31)[:, None]
    _, total = gmr(model, x_in, [0], [1], covariance="total")
    _, paper = gmr(model, x_in, [0], [1], covariance="paper")
    assert np.all(total[:, 0, 0] >= paper[:, 0, 0] - 1e-15)  # sum h^2 C <= sum h C <= total


def test_paper_covariance_is_sum_of_squared_responsibilities():
    model = two_component_2d()
    x0 = np.array([[0.5]])
    _, paper = gmr(model, x0, [0], [1], covariance="paper")
    cond = model.covariances[:, 1, 1] - model.covariances[:, 1, 0] ** 2 / model.covariances[:, 0, 0]
    weights = (
        model.priors
        * np.exp(-0.5 * (0.5 - model.means[:, 0]) ** 2 / model.covariances[:, 0, 0])
        / np.sqrt(model.covariances[:, 0, 0])
    )
    h = weights / weights.sum()
    assert paper[0, 0, 0] == pytest.approx(np.sum(h**2 * cond), rel=1e-12)


def test_batch_equals_one_by_one():
    model = two_component_2d()
    x_in = np.linspace(-1, 2, 9)[:, None]
    mean, cov = gmr(model, x_in, [0], [1])
    for j in range(x_in.shape[0]):
        m_j, c_j = gmr(model, x_in[[j]], [0], [1])
        np.testing.assert_allclose(mean[j], m_j[0], rtol=1e-14)
        np.testing.assert_allclose(cov[j], c_j[0], rtol=1e-14)


def test_far_inputs_stay_finite():
    model = two_component_2d()
    mean, cov = gmr(model, np.array([[1e4], [-1e4]]), [0], [1])
    assert np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))


def test_x_in_columns_must_match_in_dims():
    with pytest.raises(ValueError, match=r"x_in must be \(N, 1\)"):
        gmr(two_component_2d(), np.zeros((4, 2)), [0], [1])
    with pytest.raises(ValueError, match=r"x_in must be \(N, 1\)"):
        gmr(two_component_2d(), np.zeros(4), [0], [1])


def test_overlapping_dims_are_rejected():
    with pytest.raises(ValueError, match="overlap"):
        gmr(two_component_2d(), np.zeros((4, 1)), [0], [0, 1])


def test_out_of_range_dims_are_rejected():
    with pytest.raises(ValueError, match="out of range"):
        gmr(two_component_2d(), np.zeros((4, 1)), [0], [2])
    with pytest.raises(ValueError, match="repeats"):
        gmr(two_component_2d(), np.zeros((4, 2)), [0, 0], [1])


def test_unknown_covariance_mode_is_rejected():
    with pytest.raises(ValueError, match="covariance="):
        gmr(two_component_2d(), np.zeros((4, 1)), [0], [1], covariance="diag")


def per_query_gmr(model: GMM, x: np.ndarray, in_dims, out_dims):
    """Eq. (3) for one input x, written out: densities by determinant and solve, no logs."""
    in_dims, out_dims = list(in_dims), list(out_dims)
    weights, means, covs = [], [], []
    for prior, mu, cov in zip(model.priors, model.means, model.covariances, strict=True):
        s_ii, s_oi = cov[np.ix_(in_dims, in_dims)], cov[np.ix_(out_dims, in_dims)]
        diff = x - mu[in_dims]
        density = np.exp(-0.5 * diff @ np.linalg.solve(s_ii, diff)) / np.sqrt(
            np.linalg.det(2.0 * np.pi * s_ii)
        )
        weights.append(prior * density)
        means.append(mu[out_dims] + s_oi @ np.linalg.solve(s_ii, diff))
        covs.append(cov[np.ix_(out_dims, out_dims)] - s_oi @ np.linalg.solve(s_ii, s_oi.T))
    h = np.array(weights) / np.sum(weights)
    mean = sum(h_i * m_i for h_i, m_i in zip(h, means, strict=True))
    total = sum(
        h_i * (c_i + np.outer(m_i, m_i)) for h_i, m_i, c_i in zip(h, means, covs, strict=True)
    )
    paper = sum(h_i**2 * c_i for h_i, c_i in zip(h, covs, strict=True))
    return mean, total - np.outer(mean, mean), paper


def three_component_6d(seed: int = 3) -> GMM:
    """The benchmark's shape: K = 3 over 6 dims (2 inputs, 4 outputs)."""
    rng = np.random.default_rng(seed)
    covs = np.stack([random_spd(rng, 6) for _ in range(3)])
    return GMM.from_parameters(np.array([0.25, 0.45, 0.3]), rng.normal(size=(3, 6)), covs)


def test_vectorised_gmr_equals_the_per_query_formula_on_2500_queries():
    model = three_component_6d()
    in_dims, out_dims = [4, 1], [0, 5, 2, 3]  # any order of dims, as given
    x_in = np.random.default_rng(4).normal(size=(2500, 2)) * 1.5
    mean, total = gmr(model, x_in, in_dims, out_dims)
    _, paper = gmr(model, x_in, in_dims, out_dims, covariance="paper")
    for j in range(x_in.shape[0]):
        ref_mean, ref_total, ref_paper = per_query_gmr(model, x_in[j], in_dims, out_dims)
        np.testing.assert_allclose(mean[j], ref_mean, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(total[j], ref_total, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(paper[j], ref_paper, rtol=0.0, atol=1e-12)


def test_conditioning_once_gives_the_numbers_of_gmr():
    model = three_component_6d()
    x_in = np.random.default_rng(5).normal(size=(50, 2))
    conditional = condition(model, [0, 1], [2, 3, 4, 5])
    mean, cov = gmr(model, x_in, [0, 1], [2, 3, 4, 5])
    np.testing.assert_array_equal(conditional.predict(x_in)[0], mean)
    np.testing.assert_array_equal(conditional.predict(x_in)[1], cov)
    np.testing.assert_array_equal(conditional.mean(x_in), mean)


@pytest.mark.parametrize("n_in", [1, 2, 3])
def test_mean_on_a_grid_equals_the_per_query_formula(n_in):
    model = three_component_6d(seed=n_in)
    in_dims, out_dims = list(range(n_in)), list(range(n_in, 6))
    axes = [np.linspace(-2.0, 2.0, 4 + d) for d in range(n_in)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, n_in)
    on_grid = condition(model, in_dims, out_dims).mean_on_grid(axes)
    assert on_grid.shape == tuple(a.size for a in axes) + (len(out_dims),)
    for point, mean in zip(grid, on_grid.reshape(-1, len(out_dims)), strict=True):
        ref_mean, _, _ = per_query_gmr(model, point, in_dims, out_dims)
        np.testing.assert_allclose(mean, ref_mean, rtol=0.0, atol=1e-12)


def test_mean_on_a_grid_needs_one_axis_per_input():
    conditional = condition(three_component_6d(), [0, 1], [2, 3, 4, 5])
    with pytest.raises(ValueError, match="axes must hold 2 grids"):
        conditional.mean_on_grid([np.linspace(0, 1, 3)])
    with pytest.raises(ValueError, match=r"axes\[1\] must be a non-empty finite 1-D grid"):
        conditional.mean_on_grid([np.linspace(0, 1, 3), np.array([0.0, np.nan])])


def test_a_component_with_a_singular_input_block_is_named():
    model = three_component_6d()
    model.covariances = model.covariances.copy()
    model.covariances[2, :2, :2] = [[1.0, 1.0], [1.0, 1.0]]  # rank 1
    with pytest.raises(ValueError, match="S\\^II of component 2 is not positive-definite"):
        condition(model, [0, 1], [2, 3, 4, 5])

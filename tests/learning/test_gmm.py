"""GMM fitted by EM (eq. 2): parameter recovery, EM behaviour, determinism, BIC, errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment
from scipy.stats import multivariate_normal

from stiffflop_learning.gmm import GMM


def known_mixture(dim: int, seed: int = 0) -> GMM:
    """Three well-separated components with random full covariances."""
    rng = np.random.default_rng(seed)
    means = np.array([[0.0, 0.0, 0.0], [4.0, 0.0, 1.0], [0.0, 5.0, -2.0]])[:, :dim]
    factors = rng.normal(size=(3, dim, dim)) * 0.5
    covariances = factors @ factors.transpose(0, 2, 1) + 0.2 * np.eye(dim)
    return GMM.from_parameters(np.array([0.5, 0.3, 0.2]), means, covariances)


def matched(fitted: GMM, true: GMM) -> np.ndarray:
    """Index of the fitted component matched to each true one (Hungarian on mean distances)."""
    cost = np.sum((fitted.means[:, None] - true.means[None]) ** 2, axis=-1)
    rows, cols = linear_sum_assignment(cost)
    return rows[np.argsort(cols)]


@pytest.mark.parametrize("dim", [2, 3])
def test_fit_recovers_known_mixture(dim):
    true = known_mixture(dim)
    X = true.sample(3000, seed=1)
    fitted = GMM(3, seed=0).fit(X)
    order = matched(fitted, true)
    # measured: means 0.036 (2-D) / 0.058 (3-D), covariances 0.054 / 0.038, priors 0.010 / 0.011
    np.testing.assert_allclose(fitted.means[order], true.means, atol=0.1)
    np.testing.assert_allclose(fitted.covariances[order], true.covariances, atol=0.1)
    np.testing.assert_allclose(fitted.priors[order], true.priors, atol=0.02)
    assert fitted.converged_
    assert fitted.priors.sum() == pytest.approx(1.0, abs=1e-12)


def test_log_likelihood_never_decreases_over_em_iterations():
    rng = np.random.default_rng(3)
    X = np.concatenate([known_mixture(3).sample(1500, seed=2), rng.uniform(-3, 6, (300, 3))])
    fitted = GMM(5, seed=0, tol=1e-10, max_iter=80).fit(X)
    history = fitted.log_likelihood_history_
    assert history.size == fitted.n_iter_ + 1
    assert fitted.n_iter_ > 10
    assert np.all(np.diff(history) >= -1e-10)


def test_em_stops_within_min_and_max_iterations():
    X = known_mixture(2).sample(500, seed=4)
    quick = GMM(3, seed=0, min_iter=5, tol=1e3).fit(X)  # huge tol: stop as soon as allowed
    assert quick.n_iter_ == 5 and quick.converged_
    capped = GMM(3, seed=0, tol=0.0, max_iter=7).fit(X)
    assert capped.n_iter_ == 7 and not capped.converged_


def test_regularisation_is_added_to_every_covariance():
    X = known_mixture(2).sample(600, seed=5)
    fitted = GMM(3, seed=0, reg=0.5).fit(X)
    assert np.all(np.linalg.eigvalsh(fitted.covariances) >= 0.5 - 1e-12)


def test_same_seed_gives_bit_identical_fit():
    X = known_mixture(3).sample(1000, seed=6)
    first = GMM(4, seed=11).fit(X)
    second = GMM(4, seed=11).fit(X)
    for name in ("priors", "means", "covariances", "log_likelihood_history_"):
        assert np.array_equal(getattr(first, name), getattr(second, name))


def test_bic_picks_the_true_number_of_components():
    X = known_mixture(3).sample(3000, seed=1)
    fitted = GMM("bic", max_components=5, seed=0).fit(X)
    assert fitted.n_components_ == 3
    assert fitted.bic_.shape == (5,)
    assert int(np.argmin(fitted.bic_)) == 2


def test_log_densities_match_scipy():
    true = known_mixture(3)
    X = true.sample(50, seed=7)
    expected = np.log(
        sum(
            p * multivariate_normal(m, c).pdf(X)
            for p, m, c in zip(true.priors, true.means, true.covariances, strict=True)
        )
    )
    np.testing.assert_allclose(true.score_samples(X), expected, rtol=1e-12)
    assert true.log_likelihood(X) == pytest.approx(np.mean(expected), rel=1e-12)


def test_responsibilities_are_stable_far_from_all_components():
    model = known_mixture(2)
    far = np.array([[1e4, -1e4], [0.0, 0.0]])
    proba = model.predict_proba(far)
    assert np.all(np.isfinite(proba))
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    assert np.isfinite(model.score_samples(far)).all()


def test_sample_is_deterministic_and_has_the_mixture_moments():
    model = known_mixture(2)
    a, b = model.sample(20000, seed=8), model.sample(20000, seed=8)
    assert np.array_equal(a, b)
    mean = model.priors @ model.means
    spread = model.means - mean
    cov = np.einsum("k,kij->ij", model.priors, model.covariances) + np.einsum(
        "k,ki,kj->ij", model.priors, spread, spread
    )
    np.testing.assert_allclose(a.mean(axis=0), mean, atol=0.05)
    np.testing.assert_allclose(np.cov(a.T), cov, atol=0.15)


def test_from_parameters_validates_priors_and_covariances():
    good = known_mixture(2)
    with pytest.raises(ValueError, match="sum to 1"):
        GMM.from_parameters(good.priors * 0.9, good.means, good.covariances)
    bad = good.covariances.copy()
    bad[0] = np.diag([1.0, -1.0])
    with pytest.raises(ValueError, match="not positive-definite"):
        GMM.from_parameters(good.priors, good.means, bad)
    asym = good.covariances.copy()
    asym[1, 0, 1] += 0.5
    with pytest.raises(ValueError, match="symmetric"):
        GMM.from_parameters(good.priors, good.means, asym)
    with pytest.raises(ValueError, match="shape"):
        GMM.from_parameters(good.priors[:2], good.means, good.covariances)


def test_non_finite_data_is_rejected():
    X = known_mixture(2).sample(100, seed=9)
    X[3, 1] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        GMM(2, seed=0).fit(X)


def test_data_must_be_two_dimensional():
    with pytest.raises(ValueError, match="2-D"):
        GMM(2, seed=0).fit(np.zeros(50))


def test_too_few_points_for_the_components():
    X = np.random.default_rng(0).normal(size=(11, 3))  # rule: N >= K*(D+1) = 12
    with pytest.raises(ValueError, match=r"N >= K\*\(D\+1\) = 12"):
        GMM(3, seed=0).fit(X)
    with pytest.raises(ValueError, match="max_components"):
        GMM("bic", max_components=3, seed=0).fit(X)


def test_degenerate_data_without_regularisation_is_singular():
    X = np.random.default_rng(0).normal(size=(200, 2))
    X[:, 1] = 0.0  # all points on a line
    with pytest.raises(ValueError, match="not positive-definite even after adding reg=0"):
        GMM(2, seed=0, reg=0.0).fit(X)
    GMM(2, seed=0).fit(X)  # the default reg makes it well posed


@pytest.mark.parametrize("bad", [0, -1, 2.5, "aic", None])
def test_bad_n_components_is_rejected(bad):
    with pytest.raises(ValueError, match="n_components"):
        GMM(bad)


def test_unfitted_model_refuses_inference():
    with pytest.raises(ValueError, match="not fitted"):
        GMM(2).predict_proba(np.zeros((3, 2)))


def test_restarts_keep_the_best_likelihood_and_stay_deterministic():
    rng = np.random.default_rng(3)
    centres = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0], [4.0, 4.0], [2.0, 8.0]])
    X = np.concatenate([c + 0.4 * rng.standard_normal((200, 2)) for c in centres])
    single = [GMM(5, seed=s).fit(X).log_likelihood(X) for s in range(4)]
    multi = GMM(5, n_init=4, seed=0).fit(X)
    again = GMM(5, n_init=4, seed=0).fit(X)
    # restarts draw their k-means++ seeds from one rng: never worse than the first start
    assert multi.log_likelihood(X) >= single[0] - 1e-12
    np.testing.assert_array_equal(multi.means, again.means)
    with pytest.raises(ValueError, match="n_init"):
        GMM(3, n_init=0)

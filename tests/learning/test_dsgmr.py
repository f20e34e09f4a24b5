"""DS-GMR surface attractors (eqs. 1, 4, endnote a): attractor, integration, reproduction."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from scipy.linalg import expm

from stiffflop_learning.dsgmr import (
    DEFAULT_KP,
    DSGMR,
    attractor_surfaces,
    critical_damping,
    integrate_attractor,
)

T_GRID = np.linspace(0.0, 1.0, 101)
S_GRID = np.linspace(0.0, 1.0, 21)


def reaching_surfaces(t: np.ndarray, s: np.ndarray):
    """Octopus-like 4-channel surfaces x(t, s) = a(s) phi(t) with a minimum-jerk phase phi
    (at rest at t = 0 and t = 1), plus the exact x_d and x_dd."""
    grid_t, grid_s = np.meshgrid(t, s, indexing="ij")
    phase = 10 * grid_t**3 - 15 * grid_t**4 + 6 * grid_t**5
    phase_d = 30 * grid_t**2 - 60 * grid_t**3 + 30 * grid_t**4
    phase_dd = 60 * grid_t - 180 * grid_t**2 + 120 * grid_t**3
    amplitude = np.stack(
        [0.8 * grid_s, 0.5 * np.sin(np.pi * grid_s), 0.3 * grid_s**2, 0.1 * grid_s], axis=-1
    )  # theta_z, theta_y, theta_x (rad), delta_L
    return (
        amplitude * phase[..., None],
        amplitude * phase_d[..., None],
        amplitude * phase_dd[..., None],
    )


@pytest.fixture(scope="module")
def fitted():
    x, _, _ = reaching_surfaces(T_GRID, S_GRID)
    return DSGMR(3, seed=0).fit(T_GRID, S_GRID, x), x


def test_default_gains_are_critically_damped():
    model = DSGMR()
    assert model.kp == DEFAULT_KP == 100.0
    assert model.kv == critical_damping(100.0) == 20.0


def test_attractor_of_a_quadratic_in_t_is_exact():
    t = np.array([0.0, 0.1, 0.25, 0.3, 0.6, 0.65, 1.0])  # non-uniform grid
    rng = np.random.default_rng(0)
    a, b, c = rng.normal(size=(3, 1, 5, 4))
    x = a + b * t[:, None, None] + c * t[:, None, None] ** 2
    kp, kv = 50.0, 9.0
    expected = 2 * c / kp + (kv / kp) * (b + 2 * c * t[:, None, None]) + x  # eq. (1)
    np.testing.assert_allclose(attractor_surfaces(x, t, kp, kv), expected, atol=1e-12)


def test_integration_is_exact_for_an_attractor_linear_in_t():
    # y = a + r t is tracked at the steady lag x = y - (kV/kP) r; exact on any grid
    kp, kv, a, r = 100.0, 20.0, 0.3, 1.7
    t = np.array([0.0, 0.1, 0.5, 0.55, 1.0])
    y = np.broadcast_to((a + r * t)[:, None, None], (5, 3, 2))
    x = integrate_attractor(
        y, t, kp, kv, x0=np.full((3, 2), a - kv * r / kp), xd0=np.full((3, 2), r), substeps=1
    )
    np.testing.assert_allclose(x, y - kv * r / kp, atol=1e-14)


def test_integration_is_stable_for_very_stiff_gains():
    t = np.linspace(0, 1, 5)
    y = np.broadcast_to(t[:, None, None], (5, 2, 1))
    x = integrate_attractor(y, t, 1e6, None, x0=np.zeros((2, 1)), substeps=1)
    np.testing.assert_allclose(x[-1], 1.0 - 2e3 / 1e6, atol=1e-9)  # steady lag kV r / kP


def test_exact_attractor_reproduces_the_data():
    x, x_d, x_dd = reaching_surfaces(T_GRID, S_GRID)
    kp, kv = DEFAULT_KP, critical_damping(DEFAULT_KP)
    y_exact = x_dd / kp + (kv / kp) * x_d + x  # eq. (1) with exact derivatives
    recovered = integrate_attractor(y_exact, T_GRID, kp, kv, x0=x[0], xd0=x_d[0])
    # measured max error: 3.9e-5 with substeps=1, 2.4e-6 with the default 4
    assert np.max(np.abs(recovered - x)) < 5e-6
    y_numeric = attractor_surfaces(x, T_GRID, kp, kv)  # finite differences: 3.8e-3 off y_exact
    recovered = integrate_attractor(y_numeric, T_GRID, kp, kv, x0=x[0], xd0=x_d[0])
    assert np.max(np.abs(recovered - x)) < 2e-4  # measured 1.06e-4


def test_substeps_improve_a_coarse_grid():
    t = np.linspace(0, 1, 11)
    x, x_d, x_dd = reaching_surfaces(t, S_GRID)
    y = x_dd / 100.0 + 0.2 * x_d + x
    errors = [
        np.max(np.abs(integrate_attractor(y, t, 100.0, None, x0=x[0], xd0=x_d[0], substeps=m) - x))
        for m in (1, 4)
    ]
    assert errors[0] < 5e-3 and errors[1] < 4e-4  # measured 3.9e-3 and 2.6e-4


def test_fit_builds_the_augmented_dataset(fitted):
    model, _ = fitted
    assert model.gmm.dim == 6  # xi = [t, s, y] with D = 4
    assert model.n_channels == 4
    assert model.out_dims == (2, 3, 4, 5)


def test_reproduction_matches_the_demonstration(fitted):
    model, x = fitted
    reproduced = model.reproduce(T_GRID, S_GRID)
    rms = np.sqrt(np.mean((reproduced - x) ** 2))
    assert reproduced.shape == x.shape
    assert rms < 0.035  # measured 0.0324 with K=3, seed=0 (data RMS 0.19; K=5 gives 0.013)


def test_attractor_covariances_are_positive_definite(fitted):
    model, _ = fitted
    y, cov = model.attractor(T_GRID[::10], S_GRID[::5])
    assert y.shape == (11, 5, 4) and cov.shape == (11, 5, 4, 4)
    assert np.all(np.linalg.eigvalsh(cov) > 0)


def test_initial_profile_comes_from_the_attractor_at_t0(fitted):
    model, _ = fitted
    y, _ = model.attractor(T_GRID[:1], S_GRID)
    reproduced = model.reproduce(T_GRID, S_GRID)
    # reproduce evaluates GMR on the grid (ConditionalGMM.mean_on_grid), attractor point by
    # point: the same numbers to round-off, not bit for bit (BLAS kernels differ by shape)
    np.testing.assert_allclose(reproduced[0], y[0], rtol=0.0, atol=1e-12)


def test_perturbation_decays_back_to_the_reproduction(fitted):
    model, _ = fitted
    unperturbed = model.reproduce(T_GRID, S_GRID)
    delta = np.full((S_GRID.size, 4), 0.2)
    perturbed = model.reproduce(T_GRID, S_GRID, perturbation=(50, delta))  # at t = 0.5
    ratio = np.linalg.norm(perturbed - unperturbed, axis=(1, 2)) / np.linalg.norm(delta)
    np.testing.assert_allclose(ratio[:50], 0.0, atol=1e-12)
    assert ratio[50] == pytest.approx(1.0)
    assert np.all(np.diff(ratio[50:]) <= 1e-12)  # monotone decay (critical damping)
    assert ratio[-1] < 0.05  # measured 0.0404
    omega_tau = np.sqrt(model.kp) * (T_GRID[50:] - 0.5)
    np.testing.assert_allclose(ratio[50:], (1 + omega_tau) * np.exp(-omega_tau), atol=1e-9)


def test_callable_perturbation_equals_the_indexed_form(fitted):
    model, _ = fitted
    delta = np.random.default_rng(1).normal(size=(S_GRID.size, 4)) * 0.1
    indexed = model.reproduce(T_GRID, S_GRID, perturbation=(30, delta))
    by_call = model.reproduce(T_GRID, S_GRID, perturbation=lambda j, t: delta if j == 30 else None)
    np.testing.assert_array_equal(indexed, by_call)


def test_from_gmm_gives_the_same_model(fitted):
    model, _ = fitted
    rebuilt = DSGMR.from_gmm(model.gmm, kp=model.kp, kv=model.kv)
    np.testing.assert_array_equal(
        rebuilt.reproduce(T_GRID, S_GRID), model.reproduce(T_GRID, S_GRID)
    )


def test_same_seed_gives_bit_identical_reproduction():
    x, _, _ = reaching_surfaces(T_GRID[::2], S_GRID[::2])
    first = DSGMR(3, seed=4).fit(T_GRID[::2], S_GRID[::2], x).reproduce(T_GRID, S_GRID)
    second = DSGMR(3, seed=4).fit(T_GRID[::2], S_GRID[::2], x).reproduce(T_GRID, S_GRID)
    assert np.array_equal(first, second)


def test_several_demonstrations_are_stacked():
    x, _, _ = reaching_surfaces(T_GRID[::4], S_GRID[::4])
    model = DSGMR(2, seed=0).fit(T_GRID[::4], S_GRID[::4], np.stack([x, 1.1 * x]))
    assert model.gmm.dim == 6


def test_wrong_surface_shape_is_rejected():
    with pytest.raises(ValueError, match=r"x must be \(n_t=101, n_s=21, D\)"):
        DSGMR().fit(T_GRID, S_GRID, np.zeros((101, 20, 4)))


def test_non_increasing_time_grid_is_rejected():
    with pytest.raises(ValueError, match="strictly increasing"):
        attractor_surfaces(np.zeros((3, 2, 1)), np.array([0.0, 0.5, 0.5]), 100.0, None)


def test_non_positive_stiffness_is_rejected():
    with pytest.raises(ValueError, match="kp=0"):
        DSGMR(kp=0.0)


def test_perturbation_of_wrong_shape_is_rejected(fitted):
    model, _ = fitted
    with pytest.raises(ValueError, match="perturbation delta must have shape"):
        model.reproduce(T_GRID, S_GRID, perturbation=(10, np.zeros(4)))


def test_unfitted_model_refuses_to_reproduce():
    with pytest.raises(ValueError, match="not fitted"):
        DSGMR().reproduce(T_GRID, S_GRID)


def step_by_step(y_nodes, t_nodes, substeps, x0, xd0, kp, kv, jumps=None):
    """Eq. (4) as first written: expm of the augmented system on every step, stepped in turn.

    jumps: {grid index: delta} added to x at that index (the perturbation)."""
    jumps = jumps or {}
    m = np.array([[0.0, 1.0, 0.0, 0.0], [-kp, -kv, kp, 0.0], [0, 0, 0, 1.0], [0, 0, 0, 0]])
    pos, vel = x0 + jumps.get(0, 0.0), xd0.copy()
    out = [pos]
    for j in range(1, (t_nodes.size - 1) // substeps + 1):
        for i in range((j - 1) * substeps, j * substeps):
            h = t_nodes[i + 1] - t_nodes[i]
            e = expm(m * h)
            slope = (y_nodes[i + 1] - y_nodes[i]) / h
            pos, vel = (
                e[0, 0] * pos + e[0, 1] * vel + e[0, 2] * y_nodes[i] + e[0, 3] * slope,
                e[1, 0] * pos + e[1, 1] * vel + e[1, 2] * y_nodes[i] + e[1, 3] * slope,
            )
        pos = pos + jumps.get(j, 0.0)
        out.append(pos)
    return np.stack(out)


@pytest.mark.parametrize("substeps", [1, 4])
@pytest.mark.parametrize("uniform", [True, False])
def test_cached_linear_map_equals_stepping_expm_on_every_step(substeps, uniform):
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 1.0, 51) if uniform else np.sort(rng.uniform(0.0, 1.0, 40))
    kp, kv = 400.0, critical_damping(400.0)  # the experiment's gains
    frac = np.arange(substeps) / substeps  # substeps equal steps per grid interval
    t_nodes = np.append((t[:-1, None] + frac * np.diff(t)[:, None]).ravel(), t[-1])
    y = rng.normal(size=(t.size, 7, 4))
    x0, xd0 = rng.normal(size=(7, 4)), rng.normal(size=(7, 4))
    jumps = {3: rng.normal(size=(7, 4)), 20: rng.normal(size=(7, 4))}
    x = integrate_attractor(
        y, t, kp, kv, x0=x0, xd0=xd0, substeps=substeps, perturbation=lambda j, _: jumps.get(j)
    )
    y_nodes = y if substeps == 1 else CubicSpline(t, y, axis=0)(t_nodes)
    reference = step_by_step(y_nodes, t_nodes, substeps, x0, xd0, kp, kv, jumps)
    np.testing.assert_allclose(x, reference, rtol=0.0, atol=1e-12 * np.abs(reference).max())
    assert np.array_equal(x[0], x0)  # the initial profile is x0 itself


def test_a_perturbation_is_asked_for_at_every_grid_index_in_order(fitted):
    model, _ = fitted
    asked = []
    model.reproduce(T_GRID[:11], S_GRID, perturbation=lambda j, t: asked.append((j, t)))
    assert asked == [(j, T_GRID[j]) for j in range(11)]

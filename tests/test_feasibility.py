"""The chamber map's closed forms and the feasibility projection against straightforward
reference implementations (written out here), and the projection's behaviour."""

import numpy as np
import pytest

from stiffflop_sim import model
from stiffflop_sim.controller import CCController


@pytest.fixture(scope="module")
def controller():
    """The committed scene's controller, tip projection, gravity feed-forward on."""
    return CCController(model.load_model())


def _bending_samples(cmap, n, seed=0):
    """Bending vectors (n, K, 3) over the workspace: L in [L0, 1.3 L0], |b| up to 2 rad."""
    rng = np.random.default_rng(seed)
    k = cmap.rest_length.size
    length = cmap.rest_length * (1.0 + 0.3 * rng.random((n, k)))
    bend = rng.uniform(-1.4, 1.4, (n, k, 2))
    return np.concatenate([length[..., None], bend], axis=-1)


def _reference_pressures(cmap, bending):
    """The module docstring's map, term by term, one sample at a time."""
    out = np.empty(bending.shape)
    for n, sample in enumerate(bending):
        for i, (length, bx, by) in enumerate(sample):
            force = cmap.axial_stiffness[i] * (length - cmap.rest_length[i])
            gain = cmap.bend_stiffness[i] + cmap.bend_stiffness3[i] * (bx * bx + by * by)
            mx, my = -gain * bx, -gain * by
            for c in range(3):
                area, offset = cmap.chamber_area[i, c], cmap.chamber_offset[i, c]
                theta = cmap.chamber_angle[i, c]
                out[n, i, c] = force / (3.0 * area) + 2.0 * (
                    mx * np.cos(theta) + my * np.sin(theta)
                ) / (3.0 * area * offset)
    return out


def test_the_vectorised_map_is_the_written_out_one(controller):
    cmap = controller.map
    bending = _bending_samples(cmap, 50)
    # the same expressions, the constant factors computed once: the same numbers
    np.testing.assert_array_equal(cmap.pressures(bending), _reference_pressures(cmap, bending))


def test_the_closed_form_jacobian_is_the_central_difference_of_the_map(controller):
    cmap = controller.map
    bending = _bending_samples(cmap, 200, seed=1)
    jac = cmap.pressure_jacobian(bending)
    step = 1e-6  # the map is a cubic: the truncation error is step^2 k_bend3, ~1e-12 relative
    for c in range(3):
        delta = np.zeros(3)
        delta[c] = step
        numeric = (cmap.pressures(bending + delta) - cmap.pressures(bending - delta)) / (2 * step)
        # round-off of the difference: |p| eps / step ~ 1e5 Pa * 2e-16 / 1e-6 ~ 2e-5 Pa/m
        # on entries up to 5e6 Pa/m
        np.testing.assert_allclose(jac[..., c], numeric, rtol=0, atol=1e-3)
    assert np.abs(jac[..., 1:]).max() > 1e4  # the bending columns are not trivially zero


def test_the_jacobian_of_one_module_is_that_module_of_the_full_map(controller):
    cmap = controller.map
    bending = _bending_samples(cmap, 7, seed=2)
    full = cmap.pressure_jacobian(bending)
    for i in range(cmap.rest_length.size):
        one = cmap.module(i).pressure_jacobian(bending[:, i : i + 1])[:, 0]
        np.testing.assert_array_equal(one, full[:, i])

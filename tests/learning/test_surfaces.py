"""stiffflop_learning.surfaces rotation helpers: the half-tangent route to the ZYX matrices."""

import numpy as np
import pytest

from stiffflop_learning.surfaces import euler_zyx_to_matrix


def _rx(a):
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def _ry(a):
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def _rz(a):
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


@pytest.mark.parametrize("half_tangent", [False, True])
def test_zyx_matrices_are_the_product_of_the_three_axis_rotations(half_tangent):
    rng = np.random.default_rng(0)
    angles = np.concatenate(
        [rng.uniform(-np.pi, np.pi, (200, 3)), [[np.pi, 0.0, -np.pi], [0.0, np.pi / 2, 0.0]]]
    )
    matrices = euler_zyx_to_matrix(angles, half_tangent=half_tangent)
    for (z, y, x), matrix in zip(angles, matrices, strict=True):
        np.testing.assert_allclose(matrix, _rz(z) @ _ry(y) @ _rx(x), rtol=0.0, atol=2e-15)


def test_the_default_route_is_unchanged_by_batching():
    angles = np.random.default_rng(1).normal(size=(7, 5, 3))
    batched = euler_zyx_to_matrix(angles)
    for j in range(angles.shape[1]):  # to_surfaces builds frames one link at a time
        assert np.array_equal(euler_zyx_to_matrix(angles[:, j]), batched[:, j])

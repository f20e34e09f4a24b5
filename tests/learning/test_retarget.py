"""Retargeting a continuum arm to K constant-curvature modules."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stiffflop_learning.octopus import generate_reach, preprocess
from stiffflop_learning.retarget import module_boundaries, to_modules, to_modules_with_report
from stiffflop_learning.surfaces import euler_zyx_to_matrix, frames_from_surfaces, to_surfaces
from stiffflop_sim.params import DEFAULT

MAX_BETA = DEFAULT.module.max_beta  # the robot's limits, from its one source
LIMITS = {"max_elongation": DEFAULT.module.max_elongation, "max_beta": MAX_BETA}

REST_LENGTH = 0.05  # m, L0 of a STIFF-FLOP module


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(b: float) -> np.ndarray:
    c, s = np.cos(b), np.sin(b)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def constant_curvature_arm(cc: np.ndarray, points_per_module: int) -> np.ndarray:
    """Points (K P + 1, 3) of modules cc (K, 3) = [L, alpha, beta], written out analytically.

    In its base frame module i passes through
    F(g) = [rho (1 - cos(beta g)) cos alpha, rho (1 - cos(beta g)) sin alpha, rho sin(beta g)],
    rho = L / beta, and the next module starts in the tip frame
    R_(i-1)i = Rz(alpha) Ry(beta) Rz(-alpha).
    """
    points, position, rotation = [np.zeros(3)], np.zeros(3), np.eye(3)
    gamma = np.arange(1, points_per_module + 1) / points_per_module
    for length, alpha, beta in cc:
        rho = length / beta
        local = np.stack(
            [
                rho * (1 - np.cos(beta * gamma)) * np.cos(alpha),
                rho * (1 - np.cos(beta * gamma)) * np.sin(alpha),
                rho * np.sin(beta * gamma),
            ],
            axis=-1,
        )
        points.extend(position + local @ rotation.T)
        position = position + rotation @ local[-1]
        rotation = rotation @ _rz(alpha) @ _ry(beta) @ _rz(-alpha)
    return np.array(points)


def _random_cc(rng: np.random.Generator, n_modules: int) -> np.ndarray:
    return np.stack(
        [
            rng.uniform(1.0, 1.8, n_modules) * REST_LENGTH,
            rng.uniform(-np.pi, np.pi, n_modules),
            rng.uniform(0.1, MAX_BETA, n_modules),
        ],
        axis=-1,
    )


def _angle_error(a, b) -> np.ndarray:
    return np.abs(np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b)))))


def _check_recovered(cc: np.ndarray, points_per_module: int) -> None:
    points = constant_curvature_arm(cc, points_per_module)[None]
    angles, offsets = to_surfaces(points)
    estimate = to_modules(angles, offsets, n_modules=len(cc))[0]
    theta = cc[:, 2] / points_per_module  # angle per link
    chord_error = theta**2 / 24.0  # 1 - chord / arc = 1 - sinc(theta / 2)
    np.testing.assert_allclose(estimate[:, 0], cc[:, 0], rtol=1.1 * chord_error.max())
    assert estimate[:, 0].max() <= cc[:, 0].max()  # chords are shorter than the arc
    assert _angle_error(estimate[:, 1], cc[:, 1]).max() < 1e-3
    assert np.abs(estimate[:, 2] - cc[:, 2]).max() < 1e-3


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_two_constant_curvature_modules_are_recovered(seed):
    _check_recovered(_random_cc(np.random.default_rng(seed), 2), points_per_module=100)


@pytest.mark.parametrize("seed", [10, 11])
def test_three_constant_curvature_modules_are_recovered(seed):
    _check_recovered(_random_cc(np.random.default_rng(seed), 3), points_per_module=60)


def test_straight_arm_has_zero_beta_and_full_length():
    points = np.zeros((1, 21, 3))
    points[..., 2] = np.linspace(0.0, 0.12, 21)
    cc = to_modules(*to_surfaces(points), n_modules=2)
    np.testing.assert_allclose(cc[0, :, 0], 0.06, rtol=1e-12)
    np.testing.assert_allclose(cc[0, :, 2], 0.0, atol=1e-12)


def test_alpha_is_unwrapped_over_time():
    alphas = np.linspace(0.0, 3.0 * np.pi, 40)  # two and a half turns of the bending plane
    points = np.stack(
        [constant_curvature_arm(np.array([[0.06, a, 1.0], [0.06, 0.0, 0.5]]), 30) for a in alphas]
    )
    cc = to_modules(*to_surfaces(points), n_modules=2)
    assert np.abs(np.diff(cc[:, 0, 1])).max() < 0.5  # continuous, no 2 pi jumps
    np.testing.assert_allclose(cc[:, 0, 1], alphas, atol=1e-6)


def test_module_boundaries_split_links_evenly():
    np.testing.assert_array_equal(module_boundaries(49, 2), [0, 24, 49])
    np.testing.assert_array_equal(module_boundaries(12, 3), [0, 4, 8, 12])


def test_default_reach_stays_inside_the_robot_limits():
    points = preprocess(generate_reach(), robot_length=0.118)  # the experiment's scaling
    angles, offsets = to_surfaces(points)
    cc, n_clipped = to_modules_with_report(
        angles, offsets, 2, rest_length=REST_LENGTH, clip=True, **LIMITS
    )
    assert n_clipped == 0
    length = cc[..., 0] / REST_LENGTH
    assert 1.1 <= length.min() and length.max() <= 1.7  # measured: 1.156 to 1.644 (limit 1.8)
    assert cc[..., 2].max() <= MAX_BETA  # measured: 1.52 rad
    assert np.abs(np.diff(cc[..., 1], axis=0)).max() < 0.2  # alpha is continuous


def test_clip_applies_the_hard_limits_and_counts_them():
    cc_true = np.array([[0.03, 0.5, 0.5], [0.06, 1.0, 2.5]])  # L < L0, beta > 2 pi / 3
    points = constant_curvature_arm(cc_true, 80)[None]
    angles, offsets = to_surfaces(points)
    cc, n_clipped = to_modules_with_report(
        angles, offsets, 2, rest_length=REST_LENGTH, clip=True, **LIMITS
    )
    assert n_clipped == 2
    assert cc[0, 0, 0] == REST_LENGTH
    assert cc[0, 1, 2] == pytest.approx(MAX_BETA)
    np.testing.assert_allclose(cc[0, 1, 0], 0.06, rtol=1e-4)  # in range: untouched


def test_clip_requires_rest_length():
    angles, offsets = np.zeros((1, 4, 3)), np.full((1, 4), 0.01)
    with pytest.raises(ValueError, match="clip=True needs rest_length > 0 m"):
        to_modules(angles, offsets, clip=True)


def test_more_modules_than_links_is_rejected():
    angles, offsets = np.zeros((1, 2, 3)), np.full((1, 2), 0.01)
    with pytest.raises(ValueError, match="2 link.*cannot be split into n_modules=3"):
        to_modules(angles, offsets, n_modules=3)


def test_bad_n_modules_is_rejected():
    angles, offsets = np.zeros((1, 4, 3)), np.full((1, 4), 0.01)
    with pytest.raises(ValueError, match="n_modules must be an integer >= 1, got 0"):
        to_modules(angles, offsets, n_modules=0)


def test_non_finite_angles_are_rejected():
    angles, offsets = np.zeros((1, 4, 3)), np.full((1, 4), 0.01)
    angles[0, 2, 1] = np.nan
    with pytest.raises(ValueError, match=r"angles\[0, 2, 1\] = nan is not finite"):
        to_modules(angles, offsets)


def frames_route(angles: np.ndarray, offsets: np.ndarray, n_modules: int) -> np.ndarray:
    """The module docstring's recipe, step by step: every link frame R_j, F_k = R_(b_k - 1) H_k
    with H_k halved through scipy's rotation vector, Rrel = F_(k-1)^T F_k, then the paper's
    alpha, beta and L (no unwrapping: the test angles keep alpha away from +-pi jumps)."""
    bounds = module_boundaries(offsets.shape[1], n_modules)
    frames = frames_from_surfaces(angles)
    joint = euler_zyx_to_matrix(angles[:, bounds[1:] - 1]).reshape(-1, 3, 3)
    half = Rotation.from_rotvec(0.5 * Rotation.from_matrix(joint).as_rotvec()).as_matrix()
    tips = frames[:, bounds[1:] - 1] @ half.reshape(angles.shape[0], n_modules, 3, 3)
    boundary = np.concatenate([np.broadcast_to(np.eye(3), tips[:, :1].shape), tips], axis=1)
    rel = np.swapaxes(boundary[:, :-1], -1, -2) @ boundary[:, 1:]
    alpha = np.arctan2(rel[..., 1, 2], rel[..., 0, 2])
    beta = np.arctan2(np.hypot(rel[..., 0, 2], rel[..., 1, 2]), rel[..., 2, 2])
    return np.stack([np.add.reduceat(offsets, bounds[:-1], axis=1), alpha, beta], axis=-1)


@pytest.mark.parametrize("n_modules", [1, 2, 3, 7])
def test_module_products_equal_the_link_frame_recipe(n_modules):
    rng = np.random.default_rng(n_modules)
    angles = rng.normal(scale=0.2, size=(30, 49, 3))  # 0.2 rad per joint, bends up to ~1.5 rad
    angles[:, 0] += [0.0, 0.3, 0.2]  # every module bent: alpha is well defined
    offsets = rng.uniform(1e-3, 3e-3, size=(30, 49))
    cc = to_modules(angles, offsets, n_modules)
    reference = frames_route(angles, offsets, n_modules)
    np.testing.assert_allclose(cc[..., 0], reference[..., 0], rtol=1e-14)
    np.testing.assert_allclose(cc[..., 2], reference[..., 2], rtol=0.0, atol=1e-12)
    assert reference[..., 2].min() > 1e-3
    np.testing.assert_allclose(_angle_error(cc[..., 1], reference[..., 1]), 0.0, atol=1e-11)

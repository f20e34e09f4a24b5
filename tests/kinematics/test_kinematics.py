"""Tests of the constant-curvature kinematics (paper section "STIFF-FLOP robot kinematics")."""

import subprocess
import sys
import warnings

import numpy as np
import pytest

from stiffflop_sim.kinematics import cc as kin
from stiffflop_sim.kinematics import limits as limits_module

REST_LENGTH = 0.05  # m; any positive value works, this is the order of the prototype's module


def random_cc(rng, shape, *, beta_low=0.0, beta_high=2.0 * np.pi / 3.0):
    """Random module rows [L, alpha, beta] of shape (*shape, 3)."""
    length = rng.uniform(REST_LENGTH, 1.8 * REST_LENGTH, shape)
    alpha = rng.uniform(-np.pi, np.pi, shape)
    beta = rng.uniform(beta_low, beta_high, shape)
    return np.stack([length, alpha, beta], axis=-1)


def paper_tip(cc):
    """Q with rho = L / beta, as written in the paper (beta > 0 only)."""
    length, alpha, beta = np.moveaxis(cc, -1, 0)
    rho = length / beta
    return np.stack(
        [
            rho * (1 - np.cos(beta)) * np.cos(alpha),
            rho * (1 - np.cos(beta)) * np.sin(alpha),
            rho * np.sin(beta),
        ],
        axis=-1,
    )


def paper_rotation(Q):
    """The paper's R_(i-1)i written in terms of Q."""
    q1, q2, q3 = np.moveaxis(Q, -1, 0)
    rows = [
        [-(q1**2) + q2**2 + q3**2, -2 * q2 * q1, 2 * q1 * q3],
        [-2 * q2 * q1, q1**2 + q3**2 - q2**2, 2 * q2 * q3],
        [-2 * q1 * q3, -2 * q2 * q3, q3**2 - q1**2 - q2**2],
    ]
    matrix = np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)
    return matrix / np.sum(Q * Q, axis=-1)[..., None, None]


def rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_y(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def finite_difference_jacobian(cc, step=1e-6):
    """Reference d(tip)/d(bending vectors) by central differences, one coordinate at a time."""
    v = kin.bending_vector(cc)
    n_modules = cc.shape[-2]
    columns = []
    for module in range(n_modules):
        for coordinate in range(3):
            delta = np.zeros_like(v)
            delta[..., module, coordinate] = step
            plus, _ = kin.tip_pose(kin.cc_from_bending_vector(v + delta))
            minus, _ = kin.tip_pose(kin.cc_from_bending_vector(v - delta))
            columns.append((plus - minus) / (2 * step))
    return np.stack(columns, axis=-1)


# ----------------------------------------------------------------------------- single module


def test_straight_module_tip_is_length_along_z():
    np.testing.assert_array_equal(kin.module_tip([0.07, 1.3, 0.0]), [0.0, 0.0, 0.07])


def test_straight_module_rotation_is_identity():
    np.testing.assert_array_equal(kin.module_rotation([0.07, -2.0, 0.0]), np.eye(3))


def test_straight_backbone_is_line_along_z():
    points = kin.backbone([[0.05, 0.4, 0.0], [0.08, -1.0, 0.0]], 4)
    expected_z = np.concatenate([np.linspace(0.0, 0.05, 5), 0.05 + np.linspace(0.02, 0.08, 4)])
    np.testing.assert_allclose(points[:, :2], 0.0, atol=0.0)
    np.testing.assert_allclose(points[:, 2], expected_z, rtol=1e-15, atol=1e-17)


def test_zero_beta_raises_no_warning_and_matches_small_beta_limit():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        at_zero = kin.module_tip([0.05, 0.0, 0.0])
        kin.module_from_tip(at_zero)
        kin.cc_from_rotation(np.eye(3), 0.05)
        kin.cc_from_bending_vector([0.05, 0.0, 0.0])
        kin.tip_jacobian([[0.05, 0.0, 0.0]])
    tiny = kin.module_tip([0.05, 0.0, 1e-9])
    # Q ~ L [beta/2, 0, 1 - beta^2/6] for small beta
    np.testing.assert_allclose(tiny, [0.05 * 0.5e-9, 0.0, 0.05], rtol=1e-12)


def test_module_tip_derivative_is_continuous_at_zero_beta():
    length, step = 0.05, 1e-5
    tips = kin.module_tip([[length, 0.0, -step], [length, 0.0, 0.0], [length, 0.0, step]])
    slope_below = (tips[1] - tips[0]) / step  # dQ/dbeta at -step/2
    slope_above = (tips[2] - tips[1]) / step  # dQ/dbeta at +step/2
    # dQ/dbeta -> [L/2, 0, 0] at beta = 0 from both sides; the one-sided slopes differ
    # by O(L step) only, no jump
    np.testing.assert_allclose(slope_below, [length / 2, 0.0, 0.0], atol=length * step)
    np.testing.assert_allclose(slope_above, slope_below, atol=length * step)


def test_quarter_circle_tip_is_rho_rho():
    rho = 0.04
    cc = [np.pi / 2 * rho, 0.0, np.pi / 2]
    np.testing.assert_allclose(kin.module_tip(cc), [rho, 0.0, rho], rtol=1e-15, atol=1e-17)


def test_quarter_circle_rotation_maps_z_to_plus_x():
    rotation = kin.module_rotation([np.pi / 2 * 0.04, 0.0, np.pi / 2])
    np.testing.assert_allclose(rotation @ [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], atol=1e-15)


def test_quarter_circle_at_alpha_half_pi_bends_toward_plus_y():
    rho = 0.04
    np.testing.assert_allclose(
        kin.module_tip([np.pi / 2 * rho, np.pi / 2, np.pi / 2]), [0.0, rho, rho], atol=1e-17
    )


def test_module_tip_matches_paper_rho_formula():
    cc = random_cc(np.random.default_rng(0), (200,), beta_low=0.05, beta_high=2.09)
    np.testing.assert_allclose(kin.module_tip(cc), paper_tip(cc), rtol=1e-13, atol=1e-17)


def test_module_point_endpoints_are_origin_and_tip():
    cc = random_cc(np.random.default_rng(1), (10,))
    points = kin.module_point(cc, [0.0, 1.0])
    np.testing.assert_array_equal(points[:, 0], 0.0)
    np.testing.assert_allclose(points[:, 1], kin.module_tip(cc), rtol=1e-15)


def test_module_point_lies_on_circle_at_equal_arc_spacing():
    length, alpha, beta = 0.07, 0.8, 1.9
    rho = length / beta
    gamma = np.linspace(0.0, 1.0, 11)
    points = kin.module_point([length, alpha, beta], gamma)
    centre = rho * np.array([np.cos(alpha), np.sin(alpha), 0.0])
    np.testing.assert_allclose(np.linalg.norm(points - centre, axis=-1), rho, rtol=1e-14)
    chords = np.linalg.norm(np.diff(points, axis=0), axis=-1)
    np.testing.assert_allclose(chords, 2 * rho * np.sin(beta * 0.1 / 2), rtol=1e-13)
    # all points lie in the bending plane spanned by e3 and [cos alpha, sin alpha, 0]
    normal = np.array([-np.sin(alpha), np.cos(alpha), 0.0])
    np.testing.assert_allclose(points @ normal, 0.0, atol=1e-17)


def test_module_point_broadcasts_over_leading_dims():
    cc = random_cc(np.random.default_rng(2), (4, 5))
    assert kin.module_point(cc, np.linspace(0, 1, 7)).shape == (4, 5, 7, 3)


def test_module_point_rejects_gamma_outside_unit_interval():
    with pytest.raises(ValueError, match=r"gamma must lie in \[0, 1\]"):
        kin.module_point([0.05, 0.0, 1.0], [0.0, 1.2])


def test_module_rotation_matches_paper_q_formula():
    cc = random_cc(np.random.default_rng(3), (200,), beta_low=0.05, beta_high=2.09)
    expected = paper_rotation(kin.module_tip(cc))
    np.testing.assert_allclose(kin.module_rotation(cc), expected, atol=1e-13)


def test_module_rotation_equals_rz_ry_rz():
    alpha, beta = -2.3, 1.4
    expected = rot_z(alpha) @ rot_y(beta) @ rot_z(-alpha)
    np.testing.assert_allclose(kin.module_rotation([0.05, alpha, beta]), expected, atol=1e-15)


def test_module_rotation_is_proper_rotation():
    rotation = kin.module_rotation(random_cc(np.random.default_rng(4), (200,)))
    identity = np.broadcast_to(np.eye(3), rotation.shape)
    np.testing.assert_allclose(rotation @ np.swapaxes(rotation, -1, -2), identity, atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(rotation), 1.0, atol=1e-14)


def test_module_rotation_maps_e3_to_tip_tangent():
    cc = random_cc(np.random.default_rng(5), (50,), beta_low=0.05)
    step = 1e-6
    points = kin.module_point(cc, [1.0 - 2 * step, 1.0 - step, 1.0])
    tangent = (3 * points[:, 2] - 4 * points[:, 1] + points[:, 0]) / (2 * step)  # 2nd order
    tangent /= np.linalg.norm(tangent, axis=-1, keepdims=True)
    np.testing.assert_allclose(kin.module_rotation(cc)[..., :, 2], tangent, atol=1e-7)


# ----------------------------------------------------------------------------- inverse maps


def test_module_from_tip_inverts_module_tip():
    cc = random_cc(np.random.default_rng(6), (500,))
    recovered = kin.module_from_tip(kin.module_tip(cc))
    np.testing.assert_allclose(recovered[:, [0, 2]], cc[:, [0, 2]], rtol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (recovered[:, 1] - cc[:, 1]))), 0, atol=1e-12)


def test_module_from_tip_inverts_small_bends_exactly():
    cc = np.array([[0.05, 0.7, 1e-7], [0.06, -2.0, 1e-3]])
    np.testing.assert_allclose(kin.module_from_tip(kin.module_tip(cc)), cc, rtol=1e-12)


def test_module_from_tip_of_straight_tip_is_length_zero_zero():
    np.testing.assert_array_equal(kin.module_from_tip([0.0, -0.0, 0.08]), [0.08, 0.0, 0.0])


def test_module_from_tip_matches_paper_inverse_relations():
    cc = random_cc(np.random.default_rng(7), (200,), beta_low=0.05, beta_high=np.pi - 0.05)
    Q = kin.module_tip(cc)
    radial = np.hypot(Q[:, 0], Q[:, 1])
    rho = np.sum(Q * Q, axis=-1) / (2 * radial)  # paper: rho = |Q|^2 / (2 sqrt(Q1^2 + Q2^2))
    beta = np.arccos(1 - radial / rho)  # paper: beta = arccos(1 - sqrt(Q1^2 + Q2^2) / rho)
    recovered = kin.module_from_tip(Q)
    np.testing.assert_allclose(recovered[:, 2], beta, rtol=1e-9)
    np.testing.assert_allclose(recovered[:, 0], rho * beta, rtol=1e-9)
    np.testing.assert_allclose(recovered[:, 1], np.arctan2(Q[:, 1], Q[:, 0]), atol=1e-12)


def test_module_from_tip_rejects_negative_z_axis():
    with pytest.raises(ValueError, match=r"Q\[1\] .* negative z axis"):
        kin.module_from_tip([[0.0, 0.0, 0.05], [0.0, 0.0, -0.05]])


def test_cc_from_rotation_recovers_alpha_and_beta():
    cc = random_cc(np.random.default_rng(8), (200,), beta_low=1e-3)
    recovered = kin.cc_from_rotation(kin.module_rotation(cc), cc[:, 0])
    np.testing.assert_allclose(recovered, cc, rtol=1e-12, atol=1e-12)


def test_cc_from_rotation_matches_paper_arccos_of_r33():
    cc = random_cc(np.random.default_rng(9), (200,), beta_low=0.05)
    rotation = kin.module_rotation(cc)
    recovered = kin.cc_from_rotation(rotation, 0.05)
    np.testing.assert_allclose(recovered[:, 2], np.arccos(np.clip(rotation[:, 2, 2], -1, 1)))
    np.testing.assert_allclose(recovered[:, 1], np.arctan2(rotation[:, 1, 2], rotation[:, 0, 2]))


def test_cc_from_rotation_is_exact_for_tiny_beta():
    # arccos(R33) would give ~1e-8 absolute error here; the atan2 form is exact
    recovered = kin.cc_from_rotation(kin.module_rotation([0.05, 0.3, 1e-9]), 0.05)
    np.testing.assert_allclose(recovered, [0.05, 0.3, 1e-9], rtol=1e-12)


def test_cc_from_rotation_of_identity_is_straight():
    np.testing.assert_array_equal(kin.cc_from_rotation(np.eye(3), 0.06), [0.06, 0.0, 0.0])


def test_cc_from_rotation_broadcasts_length():
    rotations = kin.module_rotation(random_cc(np.random.default_rng(10), (4, 2)))
    recovered = kin.cc_from_rotation(rotations, [0.05, 0.07])
    np.testing.assert_array_equal(recovered[..., 0], np.broadcast_to([0.05, 0.07], (4, 2)))


def test_bending_vector_round_trip():
    cc = random_cc(np.random.default_rng(11), (100,), beta_low=1e-6)
    v = kin.bending_vector(cc)
    np.testing.assert_allclose(np.hypot(v[:, 1], v[:, 2]), cc[:, 2], rtol=1e-15)
    np.testing.assert_allclose(kin.cc_from_bending_vector(v), cc, rtol=1e-13, atol=1e-15)


def test_bending_vector_of_straight_module_has_alpha_zero():
    np.testing.assert_array_equal(kin.bending_vector([0.05, 2.0, 0.0]), [0.05, 0.0, 0.0])
    np.testing.assert_array_equal(kin.cc_from_bending_vector([0.05, -0.0, 0.0]), [0.05, 0, 0])


# ----------------------------------------------------------------------------- chain


def test_two_module_tip_is_q1_plus_r01_q2():
    cc = random_cc(np.random.default_rng(12), (2,))
    position, rotation = kin.tip_pose(cc)
    q1, q2 = kin.module_tip(cc)
    r01, r12 = kin.module_rotation(cc)
    np.testing.assert_allclose(position, q1 + r01 @ q2, rtol=1e-14)  # y = Q1 + R01 Q2
    np.testing.assert_allclose(rotation, r01 @ r12, atol=1e-15)  # R02 = R01 R12


def test_three_module_chain_matches_explicit_sum():
    cc = random_cc(np.random.default_rng(13), (3,))
    q = kin.module_tip(cc)
    r = kin.module_rotation(cc)
    position, rotation = kin.tip_pose(cc)
    np.testing.assert_allclose(position, q[0] + r[0] @ q[1] + r[0] @ r[1] @ q[2], rtol=1e-14)
    np.testing.assert_allclose(rotation, r[0] @ r[1] @ r[2], atol=1e-15)


def test_single_module_tip_pose_is_module_tip_and_rotation():
    cc = random_cc(np.random.default_rng(14), (1,))
    position, rotation = kin.tip_pose(cc)
    np.testing.assert_array_equal(position, kin.module_tip(cc[0]))
    np.testing.assert_array_equal(rotation, kin.module_rotation(cc[0]))


def test_module_frames_start_at_base_and_end_at_tip():
    cc = random_cc(np.random.default_rng(15), (6, 2))
    positions, rotations = kin.module_frames(cc)
    assert positions.shape == (6, 3, 3) and rotations.shape == (6, 3, 3, 3)
    np.testing.assert_array_equal(positions[:, 0], 0.0)
    np.testing.assert_array_equal(rotations[:, 0], np.broadcast_to(np.eye(3), (6, 3, 3)))
    np.testing.assert_allclose(positions[:, 1], kin.module_tip(cc[:, 0]), rtol=1e-15)
    tip_position, tip_rotation = kin.tip_pose(cc)
    np.testing.assert_array_equal(positions[:, -1], tip_position)
    np.testing.assert_array_equal(rotations[:, -1], tip_rotation)


def test_backbone_shape_and_last_point_is_tip():
    cc = random_cc(np.random.default_rng(16), (5, 2))
    points = kin.backbone(cc, 8)
    assert points.shape == (5, 2 * 8 + 1, 3)
    np.testing.assert_array_equal(points[:, 0], 0.0)
    np.testing.assert_allclose(points[:, -1], kin.tip_pose(cc)[0], rtol=1e-14)
    np.testing.assert_allclose(points[:, 8], kin.module_tip(cc[:, 0]), rtol=1e-14)


def test_backbone_with_one_point_per_module_is_frame_origins():
    cc = random_cc(np.random.default_rng(17), (3,))
    np.testing.assert_allclose(kin.backbone(cc, 1), kin.module_frames(cc)[0], rtol=1e-14)


def test_backbone_rejects_zero_points_per_module():
    with pytest.raises(ValueError, match="points_per_module must be >= 1, got 0"):
        kin.backbone([[0.05, 0.0, 0.0]], 0)


def test_chain_broadcasts_over_time_and_batch():
    cc = random_cc(np.random.default_rng(18), (7, 4, 2))  # (T, B, K, 3)
    position, rotation = kin.tip_pose(cc)
    points = kin.backbone(cc, 5)
    jacobian = kin.tip_jacobian(cc)
    assert position.shape == (7, 4, 3) and rotation.shape == (7, 4, 3, 3)
    assert points.shape == (7, 4, 11, 3) and jacobian.shape == (7, 4, 3, 6)
    for t, b in [(0, 0), (3, 2), (6, 3)]:
        single_position, single_rotation = kin.tip_pose(cc[t, b])
        np.testing.assert_allclose(position[t, b], single_position, rtol=1e-15)
        np.testing.assert_allclose(rotation[t, b], single_rotation, rtol=1e-15, atol=1e-16)
        np.testing.assert_allclose(points[t, b], kin.backbone(cc[t, b], 5), rtol=1e-15)
        np.testing.assert_allclose(jacobian[t, b], kin.tip_jacobian(cc[t, b]), rtol=1e-15)


def test_hundred_sub_arcs_reproduce_module_tip_and_rotation():
    length, alpha, beta = 0.08, 2.2, 2.0
    sub_arcs = np.tile([length / 100, alpha, beta / 100], (100, 1))
    position, rotation = kin.tip_pose(sub_arcs)
    np.testing.assert_allclose(position, kin.module_tip([length, alpha, beta]), atol=1e-15)
    np.testing.assert_allclose(rotation, kin.module_rotation([length, alpha, beta]), atol=1e-13)


# ----------------------------------------------------------------------------- Jacobian


def test_tip_jacobian_matches_finite_differences():
    cc = random_cc(np.random.default_rng(19), (20, 2), beta_low=0.05)
    jacobian = kin.tip_jacobian(cc)
    reference = finite_difference_jacobian(cc)
    scale = np.abs(reference).max(axis=(-2, -1), keepdims=True)
    np.testing.assert_allclose(jacobian / scale, reference / scale, atol=1e-6)


def test_tip_jacobian_matches_finite_differences_at_zero_beta():
    cc = np.array(
        [
            [[0.05, 0.0, 0.0], [0.07, 0.0, 0.0]],
            [[0.06, 0.0, 0.0], [0.08, 1.0, 1.5]],
            [[0.06, -1.0, 1.2], [0.05, 0.0, 0.0]],
            [[0.06, 0.5, 1e-4], [0.09, 2.0, 0.02]],  # inside the series branch
        ]
    )
    jacobian = kin.tip_jacobian(cc)
    reference = finite_difference_jacobian(cc)
    scale = np.abs(reference).max(axis=(-2, -1), keepdims=True)
    np.testing.assert_allclose(jacobian / scale, reference / scale, atol=1e-6)


def test_tip_jacobian_of_straight_chain_is_lever_arms():
    jacobian = kin.tip_jacobian([[0.05, 0.0, 0.0], [0.07, 0.0, 0.0]])
    # straight along z: dy/dL = e3; bending bx of a module sweeps its own half length
    # plus the full lever arm of the modules above it along +x (by along +y)
    expected = np.array(
        [
            [0.0, 0.05 / 2 + 0.07, 0.0, 0.0, 0.07 / 2, 0.0],
            [0.0, 0.0, 0.05 / 2 + 0.07, 0.0, 0.0, 0.07 / 2],
            [1.0, 0.0, 0.0, 1.0, 0.0, 0.0],
        ]
    )
    np.testing.assert_allclose(jacobian, expected, atol=1e-16)


# ----------------------------------------------------------------------------- limits


def test_check_cc_accepts_workspace_and_returns_array():
    cc = [[REST_LENGTH, 3.0, 0.0], [1.8 * REST_LENGTH, -3.0, 2 * np.pi / 3]]
    np.testing.assert_array_equal(limits_module.check_cc(cc, rest_length=REST_LENGTH), cc)


def test_check_cc_names_index_of_beta_over_limit():
    cc = np.tile([REST_LENGTH, 0.0, 0.5], (13, 2, 1))
    cc[12, 1, 2] = 2.5
    message = r"cc\[12, 1, 2\] \(beta\) = 2.5 rad exceeds the module limit 2.094 rad \(2\*pi/3\)"
    with pytest.raises(ValueError, match=message):
        limits_module.check_cc(cc, rest_length=REST_LENGTH)


def test_check_cc_rejects_length_below_rest_length():
    cc = [[REST_LENGTH, 0.0, 0.1], [0.04, 0.0, 0.1]]
    message = r"cc\[1, 0\] \(L\) = 0.04 m is outside the allowed length range \[0.05, 0.09\] m"
    with pytest.raises(ValueError, match=message):
        limits_module.check_cc(cc, rest_length=REST_LENGTH)


def test_check_cc_rejects_length_over_elongation_limit():
    with pytest.raises(ValueError, match=r"traj\[0, 0\] \(L\) = 0.1 m .* \[0.05, 0.075\] m"):
        limits_module.check_cc(
            [[0.1, 0.0, 0.1]], rest_length=REST_LENGTH, max_elongation=0.5, name="traj"
        )


def test_check_cc_rejects_negative_beta():
    with pytest.raises(ValueError, match=r"cc\[0, 2\] \(beta\) = -0.1 rad is negative"):
        limits_module.check_cc([[REST_LENGTH, 0.0, -0.1]], rest_length=REST_LENGTH)


def test_check_cc_counts_further_violations():
    cc = [[0.2, 0.0, 0.1], [REST_LENGTH, 0.0, 3.0], [REST_LENGTH, 0.0, 3.0]]
    with pytest.raises(ValueError, match=r"cc\[0, 0\] \(L\).*\(2 more entries out of range\)"):
        limits_module.check_cc(cc, rest_length=REST_LENGTH)


def test_check_cc_tolerates_round_off_at_limits():
    cc = kin.cc_from_bending_vector(kin.bending_vector([1.8 * REST_LENGTH, 0.3, 2 * np.pi / 3]))
    limits_module.check_cc(cc[None], rest_length=REST_LENGTH)
    limits_module.check_cc([[REST_LENGTH * (1 - 1e-12), 0.0, 0.0]], rest_length=REST_LENGTH)


def test_check_cc_accepts_per_module_rest_length():
    cc = [[0.05, 0.0, 0.1], [0.03, 0.0, 0.1]]
    limits_module.check_cc(cc, rest_length=[0.05, 0.03])
    with pytest.raises(ValueError, match=r"cc\[1, 0\] \(L\) = 0.03 m"):
        limits_module.check_cc(cc, rest_length=0.05)


def test_check_cc_rejects_non_finite_values():
    with pytest.raises(ValueError, match=r"cc must be finite, got cc\[0, 2\] = nan"):
        limits_module.check_cc([[REST_LENGTH, 0.0, np.nan]], rest_length=REST_LENGTH)


def test_check_cc_rejects_single_row_without_module_axis():
    with pytest.raises(ValueError, match=r"cc must have shape \(\.\.\., K, 3\), got \(3,\)"):
        limits_module.check_cc([REST_LENGTH, 0.0, 0.1], rest_length=REST_LENGTH)


def test_clip_cc_clips_length_and_beta_and_counts_rows():
    cc = np.array(
        [
            [REST_LENGTH, 0.0, 0.5],  # inside
            [0.01, 0.0, 0.5],  # L too short
            [0.5, 0.0, 3.0],  # L and beta too large: one row
            [0.07, 0.0, 2.5],  # beta too large
        ]
    )
    clipped, n_clipped = limits_module.clip_cc(cc, rest_length=REST_LENGTH)
    expected = [
        [REST_LENGTH, 0.0, 0.5],
        [REST_LENGTH, 0.0, 0.5],
        [1.8 * REST_LENGTH, 0.0, 2 * np.pi / 3],
        [0.07, 0.0, 2 * np.pi / 3],
    ]
    np.testing.assert_allclose(clipped, expected, rtol=1e-15)
    assert n_clipped == 3
    limits_module.check_cc(clipped, rest_length=REST_LENGTH)


def test_clip_cc_wraps_alpha_without_counting():
    alpha = np.array([np.pi, -np.pi, 3 * np.pi, 4.0, -7.0])
    cc = np.stack([np.full(5, 0.06), alpha, np.full(5, 0.3)], axis=-1)
    clipped, n_clipped = limits_module.clip_cc(cc, rest_length=REST_LENGTH)
    assert n_clipped == 0
    assert np.all((clipped[:, 1] > -np.pi) & (clipped[:, 1] <= np.pi))
    np.testing.assert_allclose(
        clipped[:, 1], [np.pi, np.pi, np.pi, 4.0 - 2 * np.pi, -7 + 2 * np.pi]
    )
    np.testing.assert_allclose(kin.module_tip(clipped), kin.module_tip(cc), atol=1e-16)


def test_clip_cc_reflects_negative_beta_into_same_arc():
    cc = np.array([[[0.06, 0.4, -0.3]]])
    clipped, n_clipped = limits_module.clip_cc(cc, rest_length=REST_LENGTH)
    assert n_clipped == 1
    np.testing.assert_allclose(clipped, [[[0.06, 0.4 - np.pi, 0.3]]], rtol=1e-15)
    np.testing.assert_allclose(kin.module_tip(clipped), kin.module_tip(cc), atol=1e-17)


# ----------------------------------------------------------------------------- input checks


@pytest.mark.parametrize(
    ("function", "argument", "message"),
    [
        (kin.module_tip, np.zeros((4, 2)), r"cc must have shape \(\.\.\., 3\), got \(4, 2\)"),
        (kin.module_rotation, np.zeros(2), r"cc must have shape \(\.\.\., 3\), got \(2,\)"),
        (kin.module_from_tip, np.zeros((2, 4)), r"Q must have shape \(\.\.\., 3\), got \(2, 4\)"),
        (kin.bending_vector, np.zeros(5), r"cc must have shape \(\.\.\., 3\), got \(5,\)"),
        (kin.cc_from_bending_vector, np.zeros(2), r"v must have shape \(\.\.\., 3\)"),
        (kin.tip_pose, np.zeros(3), r"cc must have shape \(\.\.\., K, 3\), got \(3,\)"),
        (kin.module_frames, np.zeros((2, 2)), r"cc must have shape \(\.\.\., K, 3\)"),
        (kin.tip_jacobian, np.zeros((0, 3)), r"at least one module \(K >= 1\), got \(0, 3\)"),
        (kin.module_tip, [0.05, np.inf, 0.0], r"cc must be finite, got cc\[1\] = inf"),
        (kin.tip_pose, [[0.05, 0.0, 0.0], [np.nan, 0, 0]], r"cc must be finite, got cc\[1, 0\]"),
    ],
)
def test_public_functions_reject_bad_shape_or_non_finite_input(function, argument, message):
    with pytest.raises(ValueError, match=message):
        function(argument)


def test_cc_from_rotation_rejects_non_square_rotation():
    with pytest.raises(ValueError, match=r"R_rel must have shape \(\.\.\., 3, 3\), got \(3, 2\)"):
        kin.cc_from_rotation(np.zeros((3, 2)), 0.05)


def test_kinematics_does_not_import_mujoco():
    # the package, its parameters and errors, and the kinematics: numpy only
    code = (
        "import sys\n"
        "import stiffflop_sim.kinematics.cc\n"
        "assert 'mujoco' not in sys.modules, 'kinematics imported mujoco'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)

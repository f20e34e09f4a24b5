"""Synthetic octopus reach, recording files, pre-processing and the Euler/offset surfaces."""

from __future__ import annotations

import numpy as np
import pytest

from stiffflop_learning import octopus, surfaces
from stiffflop_learning.octopus import (
    generate_reach,
    load_recording,
    preprocess,
    resample,
    save_recording,
    smooth_surface,
)
from stiffflop_learning.surfaces import frames_from_surfaces, from_surfaces, to_surfaces


@pytest.fixture(scope="module")
def reach() -> np.ndarray:
    return generate_reach()


ROBOT_LENGTH = 0.118  # m, the experiment's scaling (stiffflop_learning.experiment.config)


@pytest.fixture(scope="module")
def processed(reach) -> np.ndarray:
    return preprocess(reach, robot_length=ROBOT_LENGTH)


def _rms(difference: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(difference**2, axis=-1))))


def _random_arm(seed: int, n_frames: int = 4, n_points: int = 60) -> np.ndarray:
    rng = np.random.default_rng(seed)
    steps = rng.normal(0.0, 0.01, size=(n_frames, n_points - 1, 3)) + [0.0, 0.0, 0.005]
    return np.concatenate([np.zeros((n_frames, 1, 3)), np.cumsum(steps, axis=1)], axis=1)


# ----------------------------------------------------------------------------- generator


def test_generate_reach_has_requested_shape_base_at_origin_along_z(reach):
    assert reach.shape == (100, 100, 3)
    np.testing.assert_array_equal(reach[:, 0], 0.0)
    first_link = reach[0, 1] - reach[0, 0]
    assert first_link[2] / np.linalg.norm(first_link) > 0.999  # pointing along +z at t = 0
    rest_length = np.linalg.norm(np.diff(reach[0], axis=0), axis=-1).sum()
    assert rest_length == pytest.approx(octopus.ARM_LENGTH, rel=1e-9)


def test_generate_reach_same_seed_is_bit_identical():
    first = generate_reach(30, 20, noise_std=1e-3, seed=7)
    second = generate_reach(30, 20, noise_std=1e-3, seed=7)
    np.testing.assert_array_equal(first, second)


def test_generate_reach_different_seed_differs():
    first = generate_reach(30, 20, noise_std=1e-3, seed=7)
    second = generate_reach(30, 20, noise_std=1e-3, seed=8)
    assert np.abs(first - second).max() > 1e-4


def test_proximal_part_elongates_by_about_a_third(reach):
    lengths = np.linalg.norm(np.diff(reach, axis=1), axis=-1).sum(axis=1)
    assert np.all(np.diff(lengths) >= 0.0)
    assert 1.25 < lengths[-1] / lengths[0] < 1.40


def test_bend_point_follows_the_minimum_jerk_profile():
    fine = generate_reach(n_points=201, n_frames=41)
    angles, _ = to_surfaces(fine)
    curvature = np.linalg.norm(angles[:, 1:, 1:], axis=-1)  # skip the base joint
    bend = (np.argmax(curvature, axis=1) + 1.5) / angles.shape[1]  # arm index of the peak
    t = np.linspace(0.0, 1.0, fine.shape[0])
    expected = octopus.BEND_START + (octopus.BEND_END - octopus.BEND_START) * octopus.minimum_jerk(
        t
    )
    # the distal curl shifts the curvature peak distally by a constant (about 0.08 of the
    # arm for the default widths); the peak must follow the minimum-jerk path up to it
    offset = np.mean(bend - expected)
    assert 0.0 <= offset < 0.12
    assert np.abs(bend - expected - offset).max() < 0.03
    # bell-shaped speed: the middle third of the movement carries most of the travel
    thirds = np.diff(np.interp([0.0, 1 / 3, 2 / 3, 1.0], t, bend))
    assert thirds[1] > 2.0 * max(thirds[0], thirds[2]) > 0.0


# ----------------------------------------------------------------------------- surfaces


def test_surfaces_round_trip_reach_to_1e_9(reach):
    angles, offsets = to_surfaces(reach)
    assert angles.shape == (100, 99, 3) and offsets.shape == (100, 99)
    back = from_surfaces(angles, offsets)
    assert np.abs(back - reach).max() <= 1e-9 * np.abs(reach).max()


def test_surfaces_round_trip_random_arm_to_1e_9():
    points = _random_arm(seed=3)
    back = from_surfaces(*to_surfaces(points))
    assert np.abs(back - points).max() <= 1e-9 * np.abs(points).max()


def test_surfaces_translate_the_base_to_the_origin():
    points = _random_arm(seed=4) + [0.3, -0.2, 0.1]
    back = from_surfaces(*to_surfaces(points))
    np.testing.assert_allclose(back, points - points[:, :1], atol=1e-12)


def test_straight_arm_along_z_has_zero_angles():
    points = np.zeros((2, 11, 3))
    points[..., 2] = np.linspace(0.0, 0.1, 11)
    angles, offsets = to_surfaces(points)
    np.testing.assert_allclose(angles, 0.0, atol=1e-15)
    np.testing.assert_allclose(offsets, 0.01, rtol=1e-12)


def test_link_frames_have_z_along_the_links(reach):
    angles, _ = to_surfaces(reach)
    frames = frames_from_surfaces(angles)
    links = np.diff(reach, axis=1)
    np.testing.assert_allclose(
        frames[..., 2], links / np.linalg.norm(links, axis=-1, keepdims=True), atol=1e-12
    )
    identity = np.swapaxes(frames, -1, -2) @ frames
    np.testing.assert_allclose(identity, np.broadcast_to(np.eye(3), identity.shape), atol=1e-12)


def test_relative_rotation_is_minimal_twist():
    rng = np.random.default_rng(5)
    directions = rng.normal(size=(200, 3))
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    rotations = surfaces.minimal_rotation(directions)
    np.testing.assert_allclose(rotations[..., 2], directions, atol=1e-12)  # e3 -> v
    # the rotation axis lies in the x-y plane (no twist about z): (R - R^T)_xy = 0
    np.testing.assert_allclose(rotations[..., 0, 1] - rotations[..., 1, 0], 0.0, atol=1e-12)


def test_zero_length_and_reversed_links_round_trip():
    points = np.array([[[0, 0, 0], [0, 0, 1], [0, 0, 1], [0, 0, 0], [1, 0, 0]]], dtype=float)
    angles, offsets = to_surfaces(points)
    assert offsets[0, 1] == 0.0
    np.testing.assert_allclose(from_surfaces(angles, offsets), points, atol=1e-12)


def test_euler_zyx_round_trip():
    rng = np.random.default_rng(6)
    angles = rng.uniform([-np.pi, -1.5, -np.pi], [np.pi, 1.5, np.pi], size=(100, 3))
    rotations = surfaces.euler_zyx_to_matrix(angles)
    np.testing.assert_allclose(surfaces.matrix_to_euler_zyx(rotations), angles, atol=1e-12)


# ----------------------------------------------------------------------------- pre-processing


def test_preprocess_gives_50_by_50_grid_base_at_origin(processed):
    assert processed.shape == (50, 50, 3)
    np.testing.assert_allclose(processed[:, 0], 0.0, atol=1e-15)


def test_preprocess_scales_initial_length_to_robot_length(processed):
    length = np.linalg.norm(np.diff(processed, axis=1), axis=-1).sum(axis=1)
    assert length[0] == pytest.approx(ROBOT_LENGTH, rel=1e-12)
    assert 1.3 < length[-1] / length[0] < 1.5  # the elongation survives the scaling


def test_preprocess_samples_uniformly_in_arc_length(reach):
    grid = preprocess(reach, degree=None)
    spacing = np.linalg.norm(np.diff(grid, axis=1), axis=-1)
    np.testing.assert_allclose(spacing / spacing.mean(axis=1, keepdims=True), 1.0, atol=0.02)


def test_degree_7_smoothing_cuts_noise_error_by_3x(reach):
    clean = preprocess(reach, degree=None, robot_length=None)
    noisy = generate_reach(noise_std=1e-3, seed=11)  # 1 mm on a 0.2 m arm
    before = _rms(preprocess(noisy, degree=None, robot_length=None) - clean)
    after = _rms(preprocess(noisy, robot_length=None) - clean)
    assert after < before / 3.0  # measured: 3.23 mm -> 0.68 mm


def test_smooth_surface_reproduces_a_degree_7_polynomial_exactly():
    t, s = np.meshgrid(np.linspace(0, 1, 20), np.linspace(0, 1, 30), indexing="ij")
    values = (t**7 - 2 * s**7 + t**3 * s**4)[..., None]
    np.testing.assert_allclose(smooth_surface(values, 7), values, atol=1e-10)


def test_reach_is_mostly_planar_theta_x_widest(processed):
    angles, _ = to_surfaces(processed)
    theta_z, theta_y, theta_x = np.ptp(angles, axis=(0, 1))
    assert theta_x > 2.0 * theta_y > 0.0
    assert theta_x > 10.0 * theta_z
    assert theta_y > 0.01 and theta_z > 1e-4  # not exactly planar


def test_bend_propagates_from_base_to_tip(processed):
    angles, _ = to_surfaces(processed)
    curvature = np.linalg.norm(angles[:, 1:, 1:], axis=-1)  # skip the base joint
    location = np.argmax(curvature, axis=1) + 1
    assert np.all(np.diff(location) >= -1)  # monotone up to one link of jitter
    assert location[0] < 0.25 * angles.shape[1] and location[-1] > 0.8 * angles.shape[1]


# ----------------------------------------------------------------------------- files


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_recording_round_trip_is_exact(tmp_path, suffix):
    points = generate_reach(12, 7, noise_std=1e-3, seed=1)
    path = save_recording(tmp_path / f"reach{suffix}", points)
    np.testing.assert_array_equal(load_recording(path), points)


def test_load_recording_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothere.npz: no such recording"):
        load_recording(tmp_path / "nothere.npz")


def test_load_recording_unsupported_extension(tmp_path):
    path = tmp_path / "reach.txt"
    path.write_text("1 2 3")
    with pytest.raises(ValueError, match=r"reach.txt: unsupported extension '.txt'"):
        load_recording(path)


def test_load_recording_corrupt_npz(tmp_path):
    path = tmp_path / "broken.npz"
    path.write_bytes(b"not a zip archive")
    with pytest.raises(ValueError, match="broken.npz: not a readable .npz"):
        load_recording(path)


def test_load_recording_npz_without_points_key(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, positions=np.zeros((3, 4, 3)))
    with pytest.raises(ValueError, match=r"other.npz: no array 'points'.*positions"):
        load_recording(path)


def test_load_recording_wrong_shape(tmp_path):
    path = tmp_path / "flat.npz"
    np.savez(path, points=np.zeros((5, 4, 2)))
    with pytest.raises(ValueError, match=r"flat.npz: points must have shape \(T, N, 3\)"):
        load_recording(path)


def test_load_recording_non_finite(tmp_path):
    points = generate_reach(5, 4)
    points[2, 3, 1] = np.nan
    path = tmp_path / "nan.npz"
    np.savez(path, points=points)
    with pytest.raises(ValueError, match=r"nan.npz: points\[2, 3, 1\] = nan is not finite"):
        load_recording(path)


def test_load_recording_too_few_frames_and_points(tmp_path):
    np.savez(tmp_path / "one.npz", points=np.zeros((1, 10, 3)))
    with pytest.raises(ValueError, match="has 1 frame.*at least 2"):
        load_recording(tmp_path / "one.npz")
    np.savez(tmp_path / "short.npz", points=np.zeros((4, 2, 3)))
    with pytest.raises(ValueError, match="has 2 point.*at least 3"):
        load_recording(tmp_path / "short.npz")


def test_load_recording_csv_bad_header(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,i,x,y,z\n0,0,0,0,0\n")
    with pytest.raises(ValueError, match="bad.csv: the CSV header must be frame,index,x,y,z"):
        load_recording(path)


def test_load_recording_csv_missing_rows(tmp_path):
    path = tmp_path / "gap.csv"
    save_recording(path, generate_reach(4, 3))
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:-1]) + "\n")
    with pytest.raises(ValueError, match=r"gap.csv: rows must cover every \(frame, index\)"):
        load_recording(path)


def test_load_recording_csv_malformed_row(tmp_path):
    path = tmp_path / "text.csv"
    path.write_text("frame,index,x,y,z\n0,0,0,zero,0\n")
    with pytest.raises(ValueError, match="text.csv: malformed CSV row"):
        load_recording(path)


# ----------------------------------------------------------------------------- bad input


def test_to_surfaces_rejects_wrong_shape():
    with pytest.raises(ValueError, match=r"points must have shape \(T, N, 3\).*got \(10, 3\)"):
        to_surfaces(np.zeros((10, 3)))


def test_to_surfaces_rejects_non_finite():
    points = _random_arm(seed=1)
    points[1, 5, 2] = np.inf
    with pytest.raises(ValueError, match=r"points\[1, 5, 2\] = inf is not finite"):
        to_surfaces(points)


def test_to_surfaces_rejects_a_single_point():
    with pytest.raises(ValueError, match="has 1 point.*at least 2"):
        to_surfaces(np.zeros((3, 1, 3)))


def test_from_surfaces_rejects_mismatched_offsets():
    with pytest.raises(ValueError, match=r"offsets must have shape \(T, n\) = \(2, 5\)"):
        from_surfaces(np.zeros((2, 5, 3)), np.zeros((2, 4)))


def test_generate_reach_rejects_bad_arguments():
    with pytest.raises(ValueError, match="n_points must be an integer >= 3, got 2"):
        generate_reach(n_points=2)
    with pytest.raises(ValueError, match="noise_std must be finite and >= 0 m, got -1"):
        generate_reach(noise_std=-1.0)
    with pytest.raises(ValueError, match="arm_length must be finite and > 0 m, got 0"):
        generate_reach(arm_length=0.0)


def test_preprocess_rejects_bad_arguments(reach):
    with pytest.raises(ValueError, match="robot_length must be finite and > 0 m"):
        preprocess(reach, robot_length=-0.1)
    with pytest.raises(ValueError, match="degree-7 fit needs more than 7 frames"):
        preprocess(reach[:5])


def test_resample_rejects_zero_length_frame():
    points = np.zeros((3, 4, 3))
    with pytest.raises(ValueError, match=r"points\[0\] has zero arc length"):
        resample(points)

"""The synthetic recordings of ``stiffflop_learning.recordings``: each is a finite (T, N, 3)
backbone, the same on every call (the noise per seed), and encodes (``pipeline.scale_recording``,
the experiment's check); the mm recording encodes to the metre one."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from stiffflop_learning import pipeline, recordings

ROBOT_LENGTH = 0.118  # m: the experiment's two-module arm


@functools.cache
def _scaled(name: str) -> np.ndarray:
    """The recording pre-processed and scaled as the experiment does (once per session: the
    degree-7 surface fit is the costly part of these tests)."""
    return pipeline.scale_recording(recordings.RECORDINGS[name][0](), ROBOT_LENGTH)


@pytest.mark.parametrize("name", sorted(recordings.RECORDINGS))
def test_each_recording_is_a_finite_backbone_that_encodes(name):
    make, description = recordings.RECORDINGS[name]
    points = make()
    assert points.ndim == 3 and points.shape[-1] == 3
    assert points.shape[0] >= 8 and points.shape[1] >= 8  # the degree-7 fit's minimum
    assert np.all(np.isfinite(points))
    assert np.array_equal(points, make())  # deterministic
    assert description and "\n" not in description
    scaled = _scaled(name)
    length = np.linalg.norm(np.diff(scaled[0], axis=0), axis=-1).sum()
    assert length == pytest.approx(ROBOT_LENGTH, rel=1e-9)


def test_there_are_at_least_eight_distinct_motions():
    scaled = {name: _scaled(name) for name in recordings.RECORDINGS}
    assert len(scaled) >= 8
    tips = {
        name: np.round(points[[10, 25, 50], -1], 4).tobytes() for name, points in scaled.items()
    }
    # only the mm recording repeats the metre one's goals exactly
    assert len(set(tips.values())) == len(tips) - 1


def test_noise_is_seeded():
    assert np.array_equal(recordings.noisy(3), recordings.noisy(3))
    assert not np.array_equal(recordings.noisy(3), recordings.noisy(4))
    difference = recordings.noisy(3) - recordings.planar_bend()
    assert np.std(difference) == pytest.approx(recordings.NOISE_STD, rel=0.02)


def test_the_mm_recording_encodes_to_the_metre_one():
    metres, millimetres = _scaled("planar_bend"), _scaled("planar_bend_mm")
    assert np.max(np.abs(millimetres - metres)) < 1e-12  # m: round-off on a 0.118 m arm
    assert np.max(np.abs(recordings.planar_bend_mm())) > 100.0  # it is in mm


def test_short_and_long_arms_differ_in_size_and_sampling_only():
    short, long, reference = recordings.short_arm(), recordings.long_arm(), recordings.planar_bend()
    assert short.shape != reference.shape != long.shape
    lengths = [np.linalg.norm(np.diff(p[0], axis=0), axis=-1).sum() for p in (short, long)]
    assert lengths == pytest.approx([0.05, 0.50], rel=1e-9)
    goals = [_scaled(name)[[10, 25, 50], -1] for name in ("long_arm", "planar_bend")]
    assert np.max(np.abs(goals[0] - goals[1])) < 1e-3  # m: the same motion, resampled

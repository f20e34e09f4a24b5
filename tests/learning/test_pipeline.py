"""stiffflop_learning.pipeline: the octopus demonstration, its 36-D policy, the goal and the
decoding."""

from __future__ import annotations

import numpy as np
import pytest

from stiffflop_learning import pipeline
from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_sim.params import DEFAULT

ROBOT_LENGTH = ExperimentConfig().robot_length


@pytest.fixture(scope="module")
def demo() -> pipeline.Demonstration:
    return task.demonstration()


def test_demo_policy_is_36_dimensional(demo):
    assert demo.policy.shape == (36,)
    assert demo.natural_scale.shape == (36,)
    assert np.all(demo.natural_scale > 0)


def test_goal_is_the_octopus_tip_at_the_three_times(demo):
    assert demo.goal.shape == (9,)
    nodes = [10, 25, 50]  # t = 0.2, 0.5, 1 on the 51-point grid
    np.testing.assert_allclose(demo.goal.reshape(3, 3), demo.points[nodes, -1], atol=1e-15)


def test_policy_to_cc_is_deterministic_with_two_modules(demo):
    first = pipeline.policy_to_cc(demo.policy, demo)
    second = pipeline.policy_to_cc(demo.policy.copy(), demo)
    assert first.shape == (demo.t.size, 2, 3)
    np.testing.assert_array_equal(first, second)


@pytest.mark.parametrize("spread", [0.3, 3.0])
def test_policy_to_cc_respects_the_hard_limits_for_wild_policies(demo, spread):
    rng = np.random.default_rng(7)
    rest, module = DEFAULT.module.rest_length, DEFAULT.module
    decoded = 0
    for _ in range(8):
        theta = demo.policy + spread * demo.natural_scale * rng.standard_normal(36)
        try:
            cc = pipeline.policy_to_cc(theta, demo)
        except pipeline.DecodingError:  # a non-finite reproduction is refused, never returned
            continue
        decoded += 1
        assert np.all(np.isfinite(cc))
        assert np.all(cc[..., 0] >= rest - 1e-12)
        assert np.all(cc[..., 0] <= (1 + module.max_elongation) * rest + 1e-12)
        assert np.all(cc[..., 2] >= 0) and np.all(cc[..., 2] <= module.max_beta + 1e-12)
    assert decoded >= 6


def test_goal_distances_are_per_time_point():
    goal = np.zeros(9)
    other = np.array([0.003, 0, 0, 0, 0.004, 0, 0, 0, 0])
    np.testing.assert_allclose(pipeline.goal_distances(other, goal), [0.003, 0.004, 0.0])


def test_reproduction_error_is_measured_in_percent_of_arm_length(demo):
    error = pipeline.policy_reproduction_error(demo)
    assert error["arm_length_m"] == pytest.approx(ROBOT_LENGTH)
    assert error["rms_percent"] == pytest.approx(100 * error["rms_m"] / ROBOT_LENGTH)
    assert 0.0 < error["rms_percent"] <= error["max_percent"] < 100.0


def test_reproduction_error_meets_the_two_percent_target():
    # the learning issue: RMS tip error of the reproduced reach <= 2 % of the arm length
    # (measured 1.7 % with 24 Gaussians, best of 8 EM restarts)
    error = task.reproduction_error()
    assert error["n_components"] == 24
    assert error["rms_percent"] <= 2.0


def test_policy_model_reproduction_error_is_reported(demo):
    # the 3-Gaussian model behind the 36-D policy is coarser (measured 6.5 %): the
    # self-refinement starts from it
    error = pipeline.policy_reproduction_error(demo)
    assert 2.0 < error["rms_percent"] < 10.0


def test_decoding_needs_the_robot_limits():
    with pytest.raises(ValueError, match="max_elongation and max_beta"):
        from stiffflop_learning import retarget

        retarget.to_modules(
            np.zeros((2, 4, 3)), np.full((2, 4), 0.01), 2, rest_length=0.05, clip=True
        )


def test_robot_limits_are_checked():
    with pytest.raises(ValueError, match="max_beta=4"):
        pipeline.RobotLimits(n_modules=2, rest_length=0.05, max_elongation=0.8, max_beta=4.0)


def planar_bend(plane_angle: float = 0.0, curvature: float = 1.5) -> np.ndarray:
    """A recording (60, 30, 3) m lying exactly in a vertical plane: a bend of constant
    curvature that grows from 0 to ``curvature`` (1/arm length), 0.1 m long, as a new user
    writes one first (plane_angle 0: the y-z plane)."""
    s = np.linspace(0.0, 1.0, 30)
    frames = []
    for kappa in np.linspace(0.0, curvature, 60):
        th = kappa * s
        side = (1 - np.cos(th)) / kappa if kappa > 0 else np.zeros_like(s)
        up = np.sin(th) / kappa if kappa > 0 else s
        frames.append(np.stack([-np.sin(plane_angle) * side, np.cos(plane_angle) * side, up], -1))
    return 0.1 * np.array(frames)


@pytest.mark.parametrize("plane_angle", [0.0, np.pi / 2, 0.5])
def test_a_recording_in_one_plane_encodes_and_decodes(plane_angle):
    # in the y-z or x-z plane two surface channels are exactly 0: the scaling used to divide by
    # their zero spread, and DS-GMR raised 'x has non-finite entries'
    raw = planar_bend(plane_angle)
    demo = pipeline.build_demonstration(
        task.robot_limits(), robot_length=ExperimentConfig().robot_length, raw=raw
    )
    assert np.all(np.isfinite(demo.policy)) and np.all(demo.natural_scale > 0)
    cc = pipeline.policy_to_cc(demo.policy, demo)
    assert np.all(np.isfinite(cc))
    # the imitation stays in the demonstration's plane: alpha of every bent module constant,
    # exactly for the y-z and x-z planes (their other channels are held at 0), to the GMM's
    # fit of the channels otherwise (measured 1.3e-4 rad at 0.5 rad)
    bent = cc[..., 2] > 0.05
    alpha = cc[..., 1][bent]
    spread = np.ptp(np.angle(np.exp(1j * (alpha - alpha[0]))))
    assert spread < (1e-9 if plane_angle in (0.0, np.pi / 2) else 1e-3)


def test_a_channel_that_does_not_vary_keeps_the_octopus_scaling():
    # the floor only acts on a channel below 1 urad / 25 um of spread: the octopus is unchanged
    # (its Delta L varies by 335 um, 13 times the floor; its angles by far more than 1 urad)
    demo = task.demonstration()
    x = demo.x.reshape(-1, 4)
    np.testing.assert_array_equal(demo.decoder.channel_scale, x.std(axis=0) / pipeline.CHANNEL_STD)
    assert np.all(x.std(axis=0) > 10 * pipeline.CHANNEL_STD_FLOOR)

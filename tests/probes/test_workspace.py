"""stiffflop_sim.probes.workspace: the pressure-feasible workspace and the octopus-to-robot
scaling."""

from __future__ import annotations

import numpy as np
import pytest

from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.goals import goal_reachability
from stiffflop_sim.control.controller import CCController
from stiffflop_sim.kinematics import cc as kinematics
from stiffflop_sim.model import generator as model
from stiffflop_sim.model import resources
from stiffflop_sim.probes import workspace


@pytest.fixture(scope="module")
def controller() -> CCController:
    # the per-module projection: the same feasible set, cheaper inside Nelder-Mead
    return CCController(model.load_model(resources.SCENE_XML), feasibility="module")


def test_a_tip_of_a_feasible_pose_is_found_again(controller):
    pose = np.array([[0.062, 0.4, 0.6], [0.066, 2.1, 0.8]])
    feasible, moved = controller.make_feasible(pose[None])
    assert moved == 0  # the pose itself is held unchanged
    target = kinematics.tip_pose(feasible[0])[0]
    reach = workspace.closest_reachable_tip(
        controller, target, workspace.default_starts(0.05, n_azimuth=3)
    )
    assert reach.distance < workspace.REACHED
    np.testing.assert_allclose(reach.tip, target, atol=workspace.REACHED)
    assert controller.make_feasible(reach.cc[None])[1] == 0  # the answer is feasible as is


def test_a_point_beyond_the_longest_arm_is_reported_at_its_distance(controller):
    longest = 2 * 1.8 * 0.05  # m: both modules straight at the elongation limit
    target = np.array([0.0, 0.0, 0.3])
    reach = workspace.closest_reachable_tip(controller, target, [np.tile([0.07, 0, 0.1], (2, 1))])
    assert reach.distance > 0.3 - longest - 1e-3  # never closer than the straight arm allows
    assert reach.distance == pytest.approx(np.linalg.norm(reach.tip - target), abs=1e-12)


def test_every_octopus_goal_is_reachable_at_the_default_scaling(controller):
    short, default = goal_reachability(
        controller, [0.11, ExperimentConfig().robot_length], extra_starts=False
    )
    # at the default scaling a feasible static pose reaches each goal (t = 0.2, 0.5, 1)
    assert np.all(default["distance_m"] < workspace.REACHED)
    # a 7 % shorter octopus puts the curled t = 0.2 pose out of reach: the choice matters
    assert short["distance_m"][0] > 1e-3


@pytest.mark.parametrize(
    "target, message",
    [(np.zeros(2), "finite \\(3,\\) point"), (np.array([0, np.nan, 0.1]), "finite \\(3,\\)")],
)
def test_bad_targets_are_refused(controller, target, message):
    with pytest.raises(ValueError, match=message):
        workspace.closest_reachable_tip(controller, target, workspace.default_starts(0.05))


def test_bad_starts_are_refused(controller):
    with pytest.raises(ValueError, match="at least one start"):
        workspace.closest_reachable_tip(controller, np.zeros(3), [])
    with pytest.raises(ValueError, match="\\(K, 3\\)"):
        workspace.closest_reachable_tip(controller, np.zeros(3), [np.zeros(6)])

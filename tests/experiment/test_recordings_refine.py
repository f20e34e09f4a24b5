"""Two recordings of the family refine on a small budget: one kinematic run of 15 iterations
(45 rollouts: 30 initial, then 15) ends with a best reward above the imitation's by MARGIN.

Measured (kinematic, 1 run, 15 iterations, seeds 0-4, the experiment's defaults: 30 initial
policies, the Delta L floor of 25 um): the gain over the imitation is 0.120, 0.125, 0.124,
0.125, 0.134 on the planar bend and 0.169, 0.040, 0.090, 0.055, 0.133 on the helix (seed 0 is
the one the test runs).  MARGIN = 0.03 is three quarters of the smallest of them (the helix,
seed 1), so another CPU's last bits, which can send the search down another seed's path,
still clear it: a search that returns the imitation, or one that explores nothing, gains 0.
The planar bend is also the regression test of a recording in one plane, which once crashed
the encoding (its theta_y and theta_z channels are zero throughout)."""

from __future__ import annotations

import pytest

from stiffflop_learning import octopus, recordings
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.runner import ReproduceOptions, reproduce

MARGIN = 0.03  # reward (module docstring)


@pytest.mark.parametrize("name", ["planar_bend", "helix"])
def test_recording_refines_above_the_imitation(tmp_path, name):
    demo = octopus.save_recording(tmp_path / f"{name}.npz", recordings.RECORDINGS[name][0]())
    config = ExperimentConfig(demo=str(demo), runs=1, iterations=15, evaluator="kinematic")
    report = reproduce(
        config, tmp_path / "out", ReproduceOptions(workers=1, video=None, progress=False)
    )
    best = report["methods"]["rwr"]["runs"][0]["iterations"][-1]["reward"]
    assert best > report["imitation"]["reward"] + MARGIN


# reward over the initial batch's best (test below)
PHYSICS_MARGIN = 0.03


def test_a_planar_recording_refines_on_physics(tmp_path):
    """The planar bend on physics, one run of 10 iterations (40 rollouts): the search gains
    on its initial batch's best.  Measured (seeds 0-4): +0.067, 0.047, 0.084, 0.070, 0.089 with
    the goal ridge of 10 um (``ExperimentConfig.rwr_goal_ridge``), +0, 0, 0.021, 0.008, 0
    without it, where the out-of-plane tip, a few um of spread, took the trust region's length
    (``rwr_regression``, "Goal block").  PHYSICS_MARGIN = 0.03: two thirds of the smallest gain
    with it, above the largest without."""
    raw = recordings.RECORDINGS["planar_bend"][0]()
    demo = octopus.save_recording(tmp_path / "planar_bend.npz", raw)
    config = ExperimentConfig(demo=str(demo), runs=1, iterations=10)
    report = reproduce(
        config, tmp_path / "out", ReproduceOptions(workers=1, video=None, progress=False)
    )
    iterations = report["methods"]["rwr"]["runs"][0]["iterations"]
    assert iterations[-1]["reward"] > iterations[0]["reward"] + PHYSICS_MARGIN

"""scripts/figure13.py: its counts agree with the report they come from, and the first-step
probe measures what its docstring says (the span of the initial draws, the trust region)."""

import numpy as np

from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.runner import ReproduceOptions, reproduce


def test_the_counts_are_the_reports_curves_at_the_named_iterations(tmp_path, load_script):
    figure13 = load_script("figure13")
    config = ExperimentConfig(evaluator="kinematic", runs=3, n_initial=20, iterations=32)
    report = reproduce(config, tmp_path, ReproduceOptions(workers=1, video=None, progress=False))
    counts = figure13.counts(report, config.n_initial)
    runs = report["methods"]["rwr"]["runs"]
    at_12 = [run["iterations"][12]["reward"] for run in runs]
    at_50 = [np.mean(run["iterations"][50 - config.n_initial]["distances_mm"]) for run in runs]
    assert counts["runs"] == 3 and counts["iterations"] == 32
    assert counts["runs_at_0.95_by_iteration_12"] == sum(r >= 0.95 for r in at_12)
    assert counts["best_reward_at_iteration_12_min"] == min(at_12)
    assert np.isclose(counts["tip_mm_mean_at_50_rollouts"], np.mean(at_50))
    fast = report["methods"]["rwr"]["summary"]["convergence_iterations"]
    assert counts["runs_at_90pct_within_10"] == sum(i <= 10 for i in fast)


def test_the_first_step_is_longer_than_gauss_newton_and_the_trust_region_shortens_it(load_script):
    """From the paper's isotropic draws (tests/experiment/test_initial_shape.py: from draws
    along the goal's directions the step is Gauss-Newton's)."""
    figure13 = load_script("figure13")
    config = ExperimentConfig(
        evaluator="kinematic", runs=2, n_initial=20, initial_shape="isotropic"
    )  # the paper's
    free = figure13.first_step(figure13.trust_region(config, None), runs=2)
    held = figure13.first_step(config, runs=2)
    # one Gauss-Newton step of the exact Jacobian more than halves the imitation's goal error
    assert free["gauss_newton_error_mm"] < 0.5 * free["demo_error_mm"]
    # the regression step inside the 19 draws' span is longer than the minimum-norm one ...
    assert min(free["rwr_first_step_length"]) > 1.3 * free["gauss_newton_step_length"]
    # ... and the experiment's trust region (4 std of the kept goals, 2 per direction) cuts it
    assert max(held["rwr_first_step_length"]) < free["gauss_newton_step_length"]

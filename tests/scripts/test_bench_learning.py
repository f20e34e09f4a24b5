"""scripts/bench_learning.py on a tiny budget: what it measures is the experiment's chain
(correctness only; no timing is asserted)."""

import pathlib
import runpy

import numpy as np

from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.rollouts import evaluators

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "scripts" / "bench_learning.py"


def test_measure_times_the_kinematic_rollouts_of_the_experiment(tmp_path):
    bench = runpy.run_path(str(SCRIPT))  # the script's globals, without running main
    arrays = tmp_path / "arrays.npz"
    figures = bench["measure"](n_rollouts=3, repeats=1, arrays_path=str(arrays))
    assert figures["kinematic"]["rollouts"] == 3 and figures["kinematic"]["failed"] == 0
    assert figures["gmr"]["queries"] == 2500
    assert {"with_covariances", "conditioned_predict", "conditioned_mean"} <= set(figures["gmr"])
    assert figures["dsgmr_integrate"]["cpu_s"] > 0.0
    batched = figures["kinematic_batched"]  # the same 3 policies, one at a time and stacked
    assert batched["failed"] == [0, 0] and batched["decoded_alone"] == 0
    assert {"one_at_a_time", "batch_20", "batch_100"} <= set(batched)
    assert max(batched["max_abs_differences"].values()) < 1e-12
    # the saved numbers are those of evaluate_policy on the search's first policies
    config = ExperimentConfig()
    demo = task.demonstration(config)
    evaluator = evaluators.KinematicEvaluator(demo.goal, config)
    noise = np.random.default_rng(0).standard_normal((3, demo.policy.size))
    policies = demo.policy + bench["SPREAD"] * demo.natural_scale * noise
    with np.load(arrays) as saved:
        for theta, cc, reward in zip(policies, saved["cc"], saved["reward"], strict=True):
            np.testing.assert_array_equal(cc, demo.decoder.cc(theta))
            assert reward == evaluators.evaluate_policy(theta, demo.decoder, evaluator).reward

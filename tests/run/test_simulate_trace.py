"""The search's slim rollouts: ``run.trace`` and ``PhysicsEvaluator.
with_records(False)`` give the numbers of the full record, bit for bit."""

import numpy as np

from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.rollouts.evaluators import PhysicsEvaluator, evaluate_policy
from stiffflop_sim.control.feasibility_box import box_lstsq, box_lstsq_batch
from stiffflop_sim.run import ControlTrace, RunOptions, Trajectory, run, trace, trajectory


def test_the_control_trace_is_the_record_at_the_control_instants(controller):
    ctl = controller
    t, cc = trajectory.demo_trajectory("sweep", n_modules=ctl.layout.n_modules)
    t = t * (0.4 / t[-1])  # 0.4 s of the sweep, with its infeasible targets
    full = run(ctl, Trajectory(t, cc), RunOptions(settle=0.1))
    slim = trace(ctl, Trajectory(t, cc), RunOptions(settle=0.1))
    assert isinstance(slim, ControlTrace)
    spc = ctl.steps_per_control
    np.testing.assert_array_equal(slim.time, full.time[::spc])
    np.testing.assert_array_equal(slim.tip, full.tip[::spc])
    for key in ("n_clipped_targets", "n_steps", "stable", "moved_targets"):
        assert slim.summary[key] == full.summary[key]
    assert full.summary["n_clipped_targets"] > 0  # the projection ran


def test_a_slim_rollout_scores_as_the_recorded_one():
    config = ExperimentConfig()
    demo = task.demonstration(config)
    full = PhysicsEvaluator(demo.goal, config)
    slim = full.with_records(False)
    assert slim is not full and full.records and not slim.records
    assert full.with_records(True) is full
    policy = demo.policy + 0.03 * np.random.default_rng(5).standard_normal(demo.policy.size)
    a = evaluate_policy(policy, demo.decoder, full)
    b = evaluate_policy(policy, demo.decoder, slim)
    assert a.record is not None and b.record is None
    np.testing.assert_array_equal(a.goal, b.goal)
    np.testing.assert_array_equal(a.tip_path, b.tip_path)
    assert a.reward == b.reward and a.n_clipped == b.n_clipped and a.ok and b.ok


def test_batched_box_least_squares_solves_each_problem_as_alone():
    rng = np.random.default_rng(3)
    a_mat = rng.standard_normal((40, 12, 6))
    b_vec = 3.0 * rng.standard_normal((40, 12))
    lo, hi = -np.ones(6), np.ones(6)
    batch = box_lstsq_batch(a_mat, b_vec, lo, hi)
    assert np.all(batch >= lo) and np.all(batch <= hi)
    active = np.isclose(np.abs(batch), 1.0).any(axis=-1)
    assert 5 < active.sum() < 40  # a mix of constrained and interior optima
    for n in range(40):
        np.testing.assert_allclose(batch[n], box_lstsq(a_mat[n], b_vec[n], lo, hi), atol=1e-12)
        # the KKT conditions of the box problem: the gradient points out of the box
        grad = a_mat[n].T @ (a_mat[n] @ batch[n] - b_vec[n])
        inside = (batch[n] > lo + 1e-9) & (batch[n] < hi - 1e-9)
        assert np.all(np.abs(grad[inside]) < 1e-9)
        assert np.all(grad[batch[n] <= lo + 1e-9] >= -1e-9)
        assert np.all(grad[batch[n] >= hi - 1e-9] <= 1e-9)

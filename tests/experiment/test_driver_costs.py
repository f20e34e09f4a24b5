"""The experiment's costs outside the rollouts, cut without changing a number: the GMM's E-step
on LAPACK's ``trtrs`` directly, workers started before the first rollout, the report's fixed
figures computed in a thread, and a worker that does not import the runner or matplotlib."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.linalg import solve_triangular

from stiffflop_learning import gmm
from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.rollouts.evaluators import KinematicEvaluator
from stiffflop_learning.experiment.rollouts.pool import RolloutPool


def _reference_densities(X, means, chol):
    """log N(x_j | mu_k, S_k) as written before: ``scipy.linalg.solve_triangular`` per k."""
    n_points, dim = X.shape
    out = np.empty((n_points, means.shape[0]))
    for k in range(means.shape[0]):
        z = solve_triangular(chol[k], (X - means[k]).T, lower=True)
        log_det = 2.0 * np.sum(np.log(np.diag(chol[k])))
        out[:, k] = -0.5 * (dim * gmm._LOG_2PI + log_det + np.sum(z * z, axis=0))
    return out


def _mixture(rng, n_comp: int, dim: int):
    means = rng.normal(size=(n_comp, dim))
    a = rng.normal(size=(n_comp, dim, dim))
    covs = a @ a.transpose(0, 2, 1) + 0.1 * np.eye(dim)
    return means, np.linalg.cholesky(covs)


@pytest.mark.parametrize("dim", [1, 2, 6, 9])  # 1: a factor that is also Fortran-ordered
def test_log_densities_equal_the_solve_triangular_ones_bit_for_bit(dim):
    rng = np.random.default_rng(dim)
    X = rng.normal(size=(500, dim))
    means, chol = _mixture(rng, 5, dim)
    got = gmm.log_gaussian_densities(X, means, chol)
    np.testing.assert_array_equal(got, _reference_densities(X, means, chol))
    fortran = np.asfortranarray(chol[0])[None]  # the other branch for any dim
    np.testing.assert_array_equal(
        gmm.log_gaussian_densities(X, means[:1], fortran),
        _reference_densities(X, means[:1], fortran),
    )


def test_a_gmm_fit_is_the_fit_with_solve_triangular(monkeypatch):
    rng = np.random.default_rng(7)
    X = np.concatenate([rng.normal(loc, 0.3, size=(150, 3)) for loc in (-2.0, 0.0, 2.0)])
    fast = gmm.GMM(4, n_init=2, seed=1).fit(X)
    monkeypatch.setattr(gmm, "log_gaussian_densities", _reference_densities)
    slow = gmm.GMM(4, n_init=2, seed=1).fit(X)
    assert fast.n_iter_ == slow.n_iter_ > 1
    for name in ("priors", "means", "covariances", "log_likelihood_history_"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)


def test_the_log_densities_reject_a_singular_factor():
    chol = np.zeros((1, 2, 2))
    chol[0, 0, 0] = 1.0  # the second diagonal entry is 0
    with pytest.raises(np.linalg.LinAlgError, match="component 0"):
        gmm.log_gaussian_densities(np.ones((3, 2)), np.zeros((1, 2)), chol)


def test_started_workers_exist_before_the_first_rollout_and_change_no_number():
    demo = task.demonstration()
    rng = np.random.default_rng(5)
    policies = [demo.policy + 0.03 * demo.natural_scale * rng.standard_normal(36) for _ in range(6)]
    evaluator = KinematicEvaluator(demo.goal, ExperimentConfig(evaluator="kinematic"))
    with RolloutPool(demo.decoder, evaluator, workers=1) as pool:
        pool.start()  # one worker: this process, nothing to start
        assert pool.worker_pids() == []
        expected = pool.map(policies)
    with RolloutPool(demo.decoder, evaluator, workers=2) as pool:
        pool.start()
        assert len(pool.worker_pids()) == 2  # before any rollout was submitted
        pool.start()  # a second call starts nothing more
        assert len(pool.worker_pids()) == 2
        got = pool.map(policies)
    assert [r.reward for r in got] == [r.reward for r in expected]
    for a, b in zip(got, expected, strict=True):
        np.testing.assert_array_equal(a.tip_path, b.tip_path)


def test_a_rollout_worker_imports_neither_the_runner_nor_matplotlib():
    probe = (
        "import json, sys\n"
        "import stiffflop_learning.experiment.rollouts.pool\n"
        "import stiffflop_learning.experiment.rollouts.evaluators\n"
        "print(json.dumps(sorted(m for m in sys.modules if m.startswith(('matplotlib', "
        "'stiffflop_learning.experiment.runner', 'stiffflop_learning.experiment.outputs', "
        "'stiffflop_learning.experiment.studies')))))\n"
        # still importable
        "from stiffflop_learning.experiment import reproduce, ExperimentConfig\n"
        "print(reproduce.__module__, ExperimentConfig.__module__)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True
    ).stdout.splitlines()
    assert json.loads(out[0]) == []
    assert out[1] == "stiffflop_learning.experiment.runner stiffflop_learning.experiment.config"

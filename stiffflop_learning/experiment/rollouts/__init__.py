"""Rollouts: a policy theta -> the robot's motion (physics or CC kinematics) -> its reward.

- ``evaluators``: ``PhysicsEvaluator`` (a controlled MuJoCo rollout) and ``KinematicEvaluator``
  (the paper's own setting), ``make_evaluator``, ``evaluate_policy`` (one policy -> one
  ``Rollout``), ``evaluate_batch`` (a batch of policies: their physics on one
  ``mujoco.batch.Batch``, the numbers of one at a time to the bit), and
  ``experiment_arm``/``experiment_run``, the one builder of the experiment's arm and run
  (the studies and ``scripts/timestep_study.py`` simulate through it too);
- ``pool``: ``RolloutPool``, rollouts in this process or in worker processes, as a queue,
  robust to dead workers and Ctrl-C;
- ``chunks``: ``Chunks``, the pools' queue, which sends the rollouts in batches (``MAX_BATCH``);
- ``ray_backend``: ``RayPool`` (``RolloutPool``'s queue on a Ray cluster), ``RaySession``,
  ``RayTasks`` (what ``search.ray_runs`` builds on);
- ``kinematic_stack``: ``evaluate_policies``, kinematic rollouts of a stack of policies in one
  call, equal to ``evaluate_policy`` one at a time to round-off.

A newcomer opens ``evaluators`` first.

The names below are this subpackage's contract, imported here from the modules that define
them (which stay importable by full name).  It imports no search, runner, output or
matplotlib: a rollout worker unpickles ``pool._work`` and so imports this package
(``tests/experiment/test_driver_costs.py``), and ``ray_backend`` imports ``ray`` only when a
Ray backend is asked for.
"""

from stiffflop_learning.experiment.rollouts.chunks import MAX_BATCH, Chunks
from stiffflop_learning.experiment.rollouts.evaluators import (
    KinematicEvaluator,
    PhysicsEvaluator,
    Rollout,
    evaluate_batch,
    evaluate_policy,
    experiment_arm,
    experiment_run,
    make_evaluator,
)
from stiffflop_learning.experiment.rollouts.kinematic_stack import evaluate_policies
from stiffflop_learning.experiment.rollouts.pool import MAX_RESTARTS, RolloutPool, WorkersKeepDying
from stiffflop_learning.experiment.rollouts.ray_backend import (
    RayPool,
    RaySession,
    RayTasks,
    check_address,
    import_ray,
    worker_context,
)

__all__ = [
    "MAX_BATCH",
    "MAX_RESTARTS",
    "Chunks",
    "KinematicEvaluator",
    "PhysicsEvaluator",
    "RayPool",
    "RaySession",
    "RayTasks",
    "Rollout",
    "RolloutPool",
    "WorkersKeepDying",
    "check_address",
    "evaluate_batch",
    "evaluate_policies",
    "evaluate_policy",
    "experiment_arm",
    "experiment_run",
    "import_ray",
    "make_evaluator",
    "worker_context",
]

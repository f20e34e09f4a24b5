"""The paper's experiment on robot rollouts: the part of ``stiffflop_learning`` that uses the
simulator.

``stiffflop_learning``'s numerical core (GMM, GMR, DS-GMR, retargeting, RWR) is numpy/scipy only;
this subpackage runs its imitation and self-refinement against ``stiffflop_sim`` rollouts.  Its
modules, by role (each subpackage's docstring says what each of its modules owns):

- ``config.ExperimentConfig``: every setting, frozen; stored in the output folder;
- ``task``: the robot limits (from ``stiffflop_sim.params``) and the demonstration;
  ``goals``: how far the demonstration's goals lie from the robot's workspace;
- ``runner.reproduce``: the experiment (``stiffflop reproduce``), run as ``ReproduceOptions``
  say (workers, backend, resume, video); ``cli``: its options;
- ``rollouts``: policy -> physics or kinematic rollout -> reward (``evaluators``, the one run
  builder ``experiment_run`` included), in worker processes (``pool.RolloutPool``, robust to
  dead workers and Ctrl-C) or on Ray (``ray_backend``), or as a stack (``kinematic_stack``);
- ``search``: RWR (eq. 5), ``ConditionedRWR`` and the CMA-ES baseline behind one ask/tell
  interface (``search``), every rollout of a run and its JSON checkpoint (``history``), the
  scheduler of a method's runs over a pool (``schedule``) and whole runs as Ray tasks
  (``ray_runs``);
- ``outputs``: report.json and policy.npz (``report``), the figures (``figures``), reach.mp4
  (``video``);
- ``studies``: the other commands, ``stiffflop primitives`` (``primitives``,
  ``primitive_report``, ``primitive_figures``), ``new-goals`` (``new_goals``) and
  ``variability`` (``variability``).

Layers: ``config``, ``task`` and ``goals`` below ``rollouts``, below ``search`` and
``outputs``, below the ``runner`` and the ``studies``; none imports one above it
(``tests/test_layers.py``).  A newcomer opens ``runner`` first.

Its names are imported on first use (PEP 562), not with the package: a rollout worker
unpickles ``rollouts.pool._work`` and so imports this package, and it needs neither the runner
nor the figures' matplotlib (0.3 s of every worker's start).
"""

import importlib

__all__ = ["ExperimentConfig", "ExperimentInterrupted", "ReproduceOptions", "reproduce"]

_WHERE = {
    "ExperimentConfig": "stiffflop_learning.experiment.config",
    "ExperimentInterrupted": "stiffflop_learning.experiment.runner",
    "ReproduceOptions": "stiffflop_learning.experiment.runner",
    "reproduce": "stiffflop_learning.experiment.runner",
}


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(_WHERE[name]), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

"""The paper's experiment on robot rollouts: the part of ``stiffflop_learning`` that uses the
simulator.

``stiffflop_learning``'s numerical core (GMM, GMR, DS-GMR, retargeting, RWR) is numpy/scipy only;
this subpackage runs its imitation and self-refinement against ``stiffflop_sim`` rollouts:

- ``config.ExperimentConfig``: every setting, frozen; stored in the output folder;
- ``task``: the robot limits (from ``stiffflop_sim.params``) and the demonstration;
- ``evaluators``: policy -> physics or kinematic rollout -> reward;
- ``pool.RolloutPool``: rollouts in worker processes, robust to dead workers and Ctrl-C;
- ``search``: RWR (eq. 5) and the CMA-ES baseline behind one ask/tell interface;
- ``history``: every rollout of a run, and its JSON checkpoint;
- ``runner.reproduce``: the experiment (``stiffflop reproduce``), run as ``ReproduceOptions``
  say (workers, backend, resume, video);
- ``report``, ``figures``, ``video``: its outputs; ``cli``: its options.

Its names are imported on first use (PEP 562), not with the package: a rollout worker
unpickles ``pool._work`` and so imports this package, and it needs neither the runner nor
the figures' matplotlib (0.3 s of every worker's start).
"""

import importlib

__all__ = ["ExperimentConfig", "ExperimentInterrupted", "ReproduceOptions", "reproduce"]

_WHERE = {
    "ExperimentConfig": "config",
    "ExperimentInterrupted": "runner",
    "ReproduceOptions": "runner",
    "reproduce": "runner",
}


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

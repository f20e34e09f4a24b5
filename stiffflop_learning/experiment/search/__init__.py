"""The search over policies, and how the runs of a method are driven.

- ``search``: ``RWR`` (the paper's eq. 5), ``ConditionedRWR`` (RWR for a new goal, from a
  refined RWR's samples) and the ``CMAES`` baseline, behind one ask/tell interface
  (``Search``, ``make_search``);
- ``initial``: the initial random policies' covariance, spread along the directions that move
  the goal (``initial_covariance``);
- ``history``: ``History``, every rollout of one run, and its JSON checkpoint
  (``save_checkpoint``, ``load_checkpoint``, ``load_rwr_search``);
- ``schedule``: the scheduler, the runs of one method advanced concurrently over a rollout
  pool (``advance``, ``steps``; ``schedule.search`` runs a method, checkpoints and resume
  included);
- ``ray_runs``: ``RayRuns``, whole runs as Ray tasks (``--ray-tasks runs``), each driven by
  ``schedule.steps`` inside its task.

A newcomer opens ``search`` first, then ``schedule``.

The names below are this subpackage's contract, imported here from the modules that define
them (which stay importable by full name).  ``schedule.search`` is reached through its
module: exported here it would hide the module ``search``.  This subpackage sits above
``rollouts`` (a search is told ``Rollout``s; the scheduler drives a pool), never below it:
``ray_runs`` lives here, not in ``rollouts``, because it drives whole runs with ``schedule``
and ``history``.
"""

from stiffflop_learning.experiment.search.history import (
    CHECKPOINT_DIR,
    History,
    load_checkpoint,
    load_rwr_search,
    save_checkpoint,
)
from stiffflop_learning.experiment.search.ray_runs import RayRuns
from stiffflop_learning.experiment.search.schedule import (
    CHECKPOINT_EVERY_S,
    Progress,
    Run,
    advance,
    steps,
)
from stiffflop_learning.experiment.search.search import (
    CMAES,
    RWR,
    ConditionedRWR,
    Search,
    make_search,
    rwr_settings,
)

__all__ = [
    "CHECKPOINT_DIR",
    "CHECKPOINT_EVERY_S",
    "CMAES",
    "RWR",
    "ConditionedRWR",
    "History",
    "Progress",
    "RayRuns",
    "Run",
    "Search",
    "advance",
    "load_checkpoint",
    "load_rwr_search",
    "make_search",
    "rwr_settings",
    "save_checkpoint",
    "steps",
]

"""Run stage: trajectories, headless controlled runs and their records.

Its contract (``__all__``, importable from ``stiffflop_sim.run``)::

    record = run(CCController(model), Trajectory(t, cc), RunOptions(settle=1.0))
    tips = trace(controller, trajectory, options).tip  # (M, 3) m at the control instants

- ``Trajectory`` (t (T,) s, cc (T, K, 3); optionally the jamming schedule ``stiffness`` (T, K)
  and the tip load ``tip_force`` (T, 3) N) and its files (``TRAJ.npz``, ``policy.npz``:
  ``read_trajectory``, ``load_trajectory``, ``save_trajectory``), the demos
  (``demo_trajectory``);
- ``RunOptions``: duration, settle, start, the tip-shift limit, the progress bar, the model file
  the record names, the home keyframe;
- ``run``: a controlled run of ``controller.model``, its ``RunRecord`` (every physics step;
  ``run.npz``, ``summary.json``); ``trace``: the same physics, its ``ControlTrace`` (the tip at
  the control instants alone, for a search); ``trace_batch``: many traces of one arm at once
  on a ``mujoco.batch.Batch``, each its own trace to the bit;
- ``replay_tips``: a record's plain-MuJoCo replay; ``locate_model``: the scene file a record or
  trajectory names.

The modules: ``trajectory``, ``simulate`` (``run``, ``trace``; a newcomer opens it first),
``start`` (the options, checks, references and static start that every run shares),
``stepping`` (the recorded run's stepping loop), ``batch`` (``trace_batch``: the batched
loop), ``record`` (the records, their replay, how a record names its model).
"""

from stiffflop_sim.run.batch import trace_batch
from stiffflop_sim.run.record import ControlTrace, RunRecord, locate_model, replay_tips
from stiffflop_sim.run.simulate import RunOptions, run, trace
from stiffflop_sim.run.trajectory import (
    Trajectory,
    demo_trajectory,
    load_trajectory,
    read_trajectory,
    save_trajectory,
)

__all__ = [
    "ControlTrace",
    "RunOptions",
    "RunRecord",
    "Trajectory",
    "demo_trajectory",
    "load_trajectory",
    "locate_model",
    "read_trajectory",
    "replay_tips",
    "run",
    "save_trajectory",
    "trace",
    "trace_batch",
]

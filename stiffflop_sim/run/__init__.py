"""Run stage: trajectories, headless controlled runs and their records.

- ``trajectory``: ``Trajectory`` and its files (``TRAJ.npz``, ``policy.npz``), the demos;
- ``simulate``: ``run_trajectory``, a controlled run;
- ``stepping``: the stepping loops;
- ``record``: ``RunRecord`` (``run.npz``, ``summary.json``), plain-MuJoCo replay, and how a
  record names its model.

A newcomer opens ``simulate`` first.
"""

"""The named choices the simulator offers, each set in one place.

Kept free of numpy and mujoco so that the command line can build its options (``--help``)
without importing the simulation.
"""

from __future__ import annotations

__all__ = ["DEMOS", "FEASIBILITY_MODES", "INITIAL_STATES"]

# built-in trajectories of ``stiffflop simulate --demo`` (``trajectory.demo_trajectory``)
DEMOS = ("static", "circle", "sweep", "press")
# where a run starts: straight at rest, or at rest at the first target (``run.RunOptions``)
INITIAL_STATES = ("home", "static")
# how an infeasible target is moved: the tip kept nearest, or each module alone (``Projector``)
FEASIBILITY_MODES = ("tip", "module")

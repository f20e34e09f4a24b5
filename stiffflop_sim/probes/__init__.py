"""Probes: measurements of the arm.

- ``arm``: deflection, shape lock, chamber step, tissue push-back;
- ``tip_errors``: static and dynamic tip errors (``tip_error_figures``: their figures);
- ``workspace``: the pressure-feasible workspace;
- ``bench``: throughput against bare ``mj_step``.

The names below are the stage's contract, imported here from the modules that define
them; ``tip_error_figures`` (matplotlib) is reached through its module, so that the probes
do not import matplotlib until a figure is drawn.

A newcomer opens ``tip_errors`` first.
"""

from stiffflop_sim.probes.arm import (
    HeldPose,
    PushBack,
    chamber_step,
    hold_pose,
    shape_lock,
    tip_deflection,
    tissue_pushback,
)
from stiffflop_sim.probes.bench import (
    bare_c,
    bare_start,
    replay_c,
    run_benchmark,
)
from stiffflop_sim.probes.tip_errors import (
    dynamic_sweep,
    dynamic_tip_error,
    random_feasible_targets,
    static_tip_errors,
    tip_error_report,
)
from stiffflop_sim.probes.workspace import (
    REACHED,
    ClosestTip,
    closest_reachable_tip,
    default_starts,
    pressure_workspace,
)

__all__ = [
    "ClosestTip",
    "HeldPose",
    "PushBack",
    "REACHED",
    "bare_c",
    "bare_start",
    "chamber_step",
    "closest_reachable_tip",
    "default_starts",
    "dynamic_sweep",
    "dynamic_tip_error",
    "hold_pose",
    "pressure_workspace",
    "random_feasible_targets",
    "replay_c",
    "run_benchmark",
    "shape_lock",
    "static_tip_errors",
    "tip_deflection",
    "tip_error_report",
    "tissue_pushback",
]

"""The experiment's outputs, written in ``stiffflop reproduce``'s ``--out`` folder.

- ``report``: report.json (``build_report``, ``write_report``; ``RunCost``), policy.npz
  (``write_policy``) and the console summary (``summary_text``);
- ``figures``: convergence.png, tips.png and sample_efficiency.png (matplotlib, Agg backend);
- ``video``: reach.mp4, the refined policy's physics rollout with the goals as markers.

A newcomer opens ``report`` first.

The names below are this subpackage's contract, imported here from the modules that define
them (which stay importable by full name).  Importing it imports matplotlib and the video
stage, so no rollout code imports it: a rollout worker needs neither
(``tests/experiment/test_driver_costs.py``).
"""

from stiffflop_learning.experiment.outputs.figures import (
    TIP_STYLES,
    demonstration_name,
    percentile_band,
    plot_convergence,
    plot_sample_efficiency,
    plot_tips,
)
from stiffflop_learning.experiment.outputs.report import (
    RunCost,
    build_report,
    convergence_iteration,
    numbers,
    summary_text,
    write_policy,
    write_report,
)
from stiffflop_learning.experiment.outputs.video import goal_labels, write_video

__all__ = [
    "TIP_STYLES",
    "RunCost",
    "build_report",
    "convergence_iteration",
    "demonstration_name",
    "goal_labels",
    "numbers",
    "percentile_band",
    "plot_convergence",
    "plot_sample_efficiency",
    "plot_tips",
    "summary_text",
    "write_policy",
    "write_report",
    "write_video",
]

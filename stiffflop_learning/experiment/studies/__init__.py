"""Studies beside the main experiment, each its own ``stiffflop`` command or script.

- ``primitives``: ``stiffflop primitives``, the paper's Fig. 7 motion primitives (bend,
  elongation, their combination) played on the physics (``build_primitives``, ``play``);
  ``primitive_report``: its report.json entries; ``primitive_figures``: primitives.png
  (``plot_primitives``) and primitives.mp4;
- ``new_goals``: ``stiffflop new-goals``, a finished ``reproduce`` run's eq. 5 model
  conditioned on new goals, and measured there (``measure_new_goals``, ``NewGoalsSettings``);
- ``variability``: ``stiffflop variability``, a jamming schedule from the demonstration's GMR
  covariance vs soft and stiff, under a tip load (``measure_variability``).

A newcomer opens ``primitives`` first.  Each command module offers the command-line protocol
(``add_arguments``, ``main``), reached through its module.

The names below are this subpackage's contract; they are imported from their modules on first
use (PEP 562), not with the package: the command line imports one study's module (and so this
package) per command, and importing all of them would load matplotlib
(``primitive_figures``) and every other study for each.  ``primitive_report.primitive_report``
is reached through its module: exported here it would hide the module.
"""

import importlib

__all__ = [
    "DISTURBANCES",
    "FORCE",
    "GOAL_RIDGE",
    "INSTANTS",
    "NewGoalsSettings",
    "build_primitives",
    "disturbance_windows",
    "marker_labels",
    "marker_times",
    "measure_new_goals",
    "measure_variability",
    "octopus_goal_variants",
    "parse_weights",
    "physics_backbone",
    "play",
    "plot_primitives",
    "read_goals",
    "rescore",
    "schedules",
    "summary_lines",
    "tip_error_rows",
    "tip_load",
    "write_goals",
]

_WHERE = {
    **dict.fromkeys(("build_primitives", "parse_weights", "play"), "primitives"),
    **dict.fromkeys(
        ("INSTANTS", "marker_labels", "marker_times", "physics_backbone", "plot_primitives"),
        "primitive_figures",
    ),
    **dict.fromkeys(
        (
            "GOAL_RIDGE",
            "NewGoalsSettings",
            "measure_new_goals",
            "octopus_goal_variants",
            "read_goals",
            "rescore",
            "write_goals",
        ),
        "new_goals",
    ),
    **dict.fromkeys(
        (
            "DISTURBANCES",
            "FORCE",
            "disturbance_windows",
            "measure_variability",
            "schedules",
            "summary_lines",
            "tip_error_rows",
            "tip_load",
        ),
        "variability",
    ),
}


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

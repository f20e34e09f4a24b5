"""System identification of a user's arm from measured tip paths (``stiffflop identify``).

``data`` reads and checks the measurements (a folder of CSV files), ``rollout`` plays one
experiment's inputs open loop on the physics, ``fit`` fits the parameters with
``mujoco.sysid`` (the ``sysid`` extra), ``report`` writes the robot file, the numbers and the
figure, and ``example`` makes example measurements of a known arm.

The names below are the stage's contract, imported here from the modules that define them;
``fit.fit`` (the fit itself) and ``report.write`` (the output folder) are reached through their
modules, whose names they share or would shadow.  A newcomer opens ``fit`` first.
"""

from stiffflop_sim.sysid.data import Experiment, read_experiment, read_experiments, write_experiment
from stiffflop_sim.sysid.example import (
    EXAMPLE_FILES,
    EXAMPLE_TRUTH,
    NOISE,
    example_inputs,
    make_example,
    measured,
)
from stiffflop_sim.sysid.fit import (
    DEFAULT_FIT,
    FITTABLE,
    Identification,
    default_keys,
    parse_fit_keys,
)
from stiffflop_sim.sysid.report import OUT_FILES
from stiffflop_sim.sysid.rollout import fit_model, predicted_tip, step_inputs

__all__ = [
    "DEFAULT_FIT",
    "EXAMPLE_FILES",
    "EXAMPLE_TRUTH",
    "FITTABLE",
    "NOISE",
    "OUT_FILES",
    "Experiment",
    "Identification",
    "default_keys",
    "example_inputs",
    "fit_model",
    "make_example",
    "measured",
    "parse_fit_keys",
    "predicted_tip",
    "read_experiment",
    "read_experiments",
    "step_inputs",
    "write_experiment",
]

"""Physics stage: what the arm does under pressure, identified on the MuJoCo model.

- ``layout``: ``ArmLayout``, the model's bodies, joints, actuators and sites by module;
- ``readout``: module states read from the model (the paper's retargeting formulas);
- ``calibration``: ``ChamberMap``, the closed-form chamber map (pressures <-> force, moment);
- ``identify``: its identification by static experiments on the physics;
- ``calibration_files``: ``calibration.json``, its cache and byte-stable writing;
- ``statics``: static equilibria and the gravity feed-forward;
- ``model_folder``: a user's model folder (``stiffflop model --params F --out DIR``): its files,
  its map and parameters;
- ``chainfk``, ``tendon_moments``: the MuJoCo chain's kinematics and the chambers' moment arms.

The names below are the stage's contract, imported here from the modules that define
them; ``readout``, ``chainfk`` and ``tendon_moments`` serve ``layout`` and ``statics`` and are
reached through their modules, as is the identification (``identify.identify``: its name is the
module's).

A newcomer opens ``calibration`` first.
"""

from stiffflop_sim.physics.calibration import (
    ChamberMap,
)
from stiffflop_sim.physics.calibration_files import (
    COMMITTED_CALIBRATION,
    load_or_identify,
    read_calibration,
    same_map,
    write_calibration,
)
from stiffflop_sim.physics.layout import (
    ArmLayout,
    model_fingerprint,
)
from stiffflop_sim.physics.model_folder import (
    MODEL_FILES,
    ModelFolder,
    write_model_folder,
)
from stiffflop_sim.physics.statics import (
    Statics,
    joint_targets,
)

__all__ = [
    "ArmLayout",
    "COMMITTED_CALIBRATION",
    "MODEL_FILES",
    "ChamberMap",
    "ModelFolder",
    "Statics",
    "joint_targets",
    "load_or_identify",
    "model_fingerprint",
    "read_calibration",
    "same_map",
    "write_model_folder",
    "write_calibration",
]

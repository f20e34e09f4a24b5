"""The paper's constant-curvature kinematics (numpy; no MuJoCo).

- ``cc``: Q and eq. 6, R_(i-1)i, the chain's tip pose and Jacobian, bending vectors;
- ``chain``: the same chain batched in bending-vector form;
- ``limits``: the workspace limits and the checks of cc targets.

The names below are the stage's contract, imported here from the modules that define
them; ``chain``'s batched forms are reached through their module (``kinematics.chain``).

A newcomer opens ``cc`` first.
"""

from stiffflop_sim.kinematics.cc import (
    backbone,
    bending_vector,
    cc_from_bending_vector,
    cc_from_rotation,
    module_frames,
    module_from_tip,
    module_point,
    module_rotation,
    tip_jacobian,
    tip_pose,
)
from stiffflop_sim.kinematics.limits import (
    LIMIT_TOLERANCE,
    MAX_BETA,
    MAX_ELONGATION,
    as_checked_array,
    check_cc,
    clip_cc,
)

__all__ = [
    "LIMIT_TOLERANCE",
    "MAX_BETA",
    "MAX_ELONGATION",
    "as_checked_array",
    "backbone",
    "bending_vector",
    "cc_from_bending_vector",
    "cc_from_rotation",
    "check_cc",
    "clip_cc",
    "module_frames",
    "module_from_tip",
    "module_point",
    "module_rotation",
    "tip_jacobian",
    "tip_pose",
]

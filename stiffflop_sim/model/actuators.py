"""The arm's inputs besides the chambers: jamming, and the external tip load.

Everything here is an ordinary MuJoCo actuator, so a run replays from its recorded ``ctrl``
in plain MuJoCo, with no model edits during a run.

**Jamming** (``params.JammingParams``).  Jammed, a module's tip stiffens by k(v) = 1 + u, its
joints by 1 + s u with s = 1 + g (``JammingParams.joint_ratio``: g is the share of the tip's
stiffness that does not jam), and their damping with them, around the joint positions q_L the
module held when jamming began.  Each joint j of stiffness k_j and damping c_j gets two
actuators:

- ``m{i}_j{j}_{axial,bend_x,bend_y}_jam``: affine gain, force = u (-s k_j q - s c_j qdot),
  with u = k(v) - 1 in [0, k_max - 1];
- ``..._jamhold``: force = s k_j h, with h = u q_L, the same joint's locked position.

Together: force = s (k(v) - 1) (-k_j (q - q_L) - c_j qdot), which is zero when jamming begins
(q = q_L, at rest), so jamming locks a shape and never pulls the module straight.  The
controller (``jamming.JamLock``) keeps q_L and writes u and h; released (v = 0), both are 0.
Why two actuators per joint and not one: the product of the input u with (q - q_L) is affine
in q only when q_L is a model constant, and a constant lock shape could not follow the
module.  Modelled: the stiffness and damping rise.  Not modelled: the jammed core's yield
and hysteresis under large loads (no STIFF-FLOP figure for either was found).

**Tip load**: ``tip_force_{x,y,z}``, site transmissions at the last module's tip site with
the base site as reference, so ctrl is the force (N) along the robot base frame's axes,
applied at the tip.
"""

from __future__ import annotations

import mujoco

from stiffflop_sim.params import RobotParams

__all__ = [
    "DELAY_NUMERIC",
    "JAMMING_GROUP",
    "JOINT_KINDS",
    "TIP_FORCE",
    "TIP_LOAD_GROUP",
    "add_jamming",
    "add_tip_load",
]

JOINT_KINDS = ("axial", "bend_x", "bend_y")  # the joints of each link's joint group
TIP_FORCE = ("tip_force_x", "tip_force_y", "tip_force_z")
# actuator groups (the chambers are group 0): the jamming actuators have their own, so a run
# that does not jam disables them with ``opt.disableactuator`` (``run.simulate``), and MuJoCo's
# viewer can hide each group
JAMMING_GROUP = 4
TIP_LOAD_GROUP = 5
# the numeric of stiffflop.xml that holds the valves' dead time pneumatic.delay (s), where > 0
DELAY_NUMERIC = "pneumatic_delay"
# ``jamhold`` ctrl h = u q_L: |q_L| is below pi for a hinge and below the module length for a
# slide (per link it is far less), so this bound never clips a real lock
_HOLD_RANGE = {"axial": 1.0, "bend_x": 3.5, "bend_y": 3.5}


def add_jamming(spec: mujoco.MjSpec, params: RobotParams, joints: list[tuple]) -> None:
    """Add the two jamming actuators of every joint ``(name, kind, stiffness, damping)``."""
    top = params.jamming.k_max - 1.0
    scale = 1.0 + params.jamming.unjammed_share  # the joints' factor per unit of the tip's
    for name, kind, stiffness, damping in joints:
        stiffness, damping = scale * stiffness, scale * damping
        spec.add_actuator(
            name=f"{name}_jam",
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            target=name,
            gaintype=mujoco.mjtGain.mjGAIN_AFFINE,
            gainprm=[0.0, -stiffness, -damping] + [0.0] * 7,
            biastype=mujoco.mjtBias.mjBIAS_NONE,
            ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
            ctrlrange=[0.0, top],
            group=JAMMING_GROUP,
        )
        bound = top * _HOLD_RANGE[kind]
        spec.add_actuator(
            name=f"{name}_jamhold",
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            target=name,
            gainprm=[stiffness] + [0.0] * 9,
            ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
            ctrlrange=[-bound, bound],
            group=JAMMING_GROUP,
        )


def add_tip_load(spec: mujoco.MjSpec, params: RobotParams) -> None:
    """Add ``tip_force_{x,y,z}``: a force (N) at the tip, along the base frame's axes."""
    for axis, name in enumerate(TIP_FORCE):
        gear = [0.0] * 6
        gear[axis] = 1.0
        spec.add_actuator(
            name=name,
            trntype=mujoco.mjtTrn.mjTRN_SITE,
            target=f"m{params.n_modules}_tip",
            refsite="base",
            gear=gear,
            ctrllimited=mujoco.mjtLimited.mjLIMITED_FALSE,
            group=TIP_LOAD_GROUP,
        )

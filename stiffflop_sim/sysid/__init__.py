"""System identification of a user's arm from measured tip paths (``stiffflop identify``).

``data`` reads and checks the measurements (a folder of CSV files), ``rollout`` plays one
experiment's inputs open loop on the physics, ``fit`` fits the parameters with
``mujoco.sysid`` (the ``sysid`` extra), ``report`` writes the robot file, the numbers and the
figure, and ``example`` makes example measurements of a known arm.
"""

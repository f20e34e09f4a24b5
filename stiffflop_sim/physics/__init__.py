"""Physics stage: what the arm does under pressure, identified on the MuJoCo model.

- ``layout``: ``ArmLayout``, the model's bodies, joints, actuators and sites by module;
- ``readout``: module states read from the model (the paper's retargeting formulas);
- ``calibration``: ``ChamberMap``, the closed-form chamber map (pressures <-> force, moment);
- ``identify``: its identification by static experiments on the physics;
- ``calibration_files``: ``calibration.json``, its cache and byte-stable writing;
- ``statics``: static equilibria and the gravity feed-forward;
- ``chainfk``, ``tendon_moments``: the MuJoCo chain's kinematics and the chambers' moment arms.

A newcomer opens ``calibration`` first.
"""

"""The paper's constant-curvature kinematics (numpy; no MuJoCo).

- ``cc``: Q and eq. 6, R_(i-1)i, the chain's tip pose and Jacobian, bending vectors;
- ``chain``: the same chain batched in bending-vector form;
- ``limits``: the workspace limits and the checks of cc targets.

A newcomer opens ``cc`` first.
"""

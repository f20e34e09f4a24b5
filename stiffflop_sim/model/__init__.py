"""Model stage: the MJCF of the arm, generated from ``params.RobotParams``.

- ``generator``: the ``MjSpec`` generator (modules as chains of short links, chambers as fixed
  tendons with lagged pressure actuators), the model folder's files, loading;
- ``actuators``: the jamming and tip-load actuators;
- ``scenes``: the shipped scenes (the arm alone, tissue), each one entry of ``SCENES``;
- ``resources``: where the shipped model folders live (package data, any install).

A newcomer opens ``generator`` first.
"""

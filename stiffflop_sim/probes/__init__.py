"""Probes: measurements of the arm.

- ``arm``: deflection, shape lock, chamber step, tissue push-back;
- ``tip_errors``: static and dynamic tip errors (``tip_error_figures``: their figures);
- ``workspace``: the pressure-feasible workspace;
- ``bench``: throughput against bare ``mj_step``.

A newcomer opens ``tip_errors`` first.
"""

"""Control stage: CC targets [L, alpha, beta] per module -> chamber pressures.

- ``controller``: ``CCController``, feed-forward + feedback with the lag inverted;
- ``feedback``: its run-time loop; ``gains``: ``ControllerGains``;
- ``reference``: the sampled, causal reference (``reference_numerics``: PCHIP and helpers);
- ``feasibility``: ``Limits`` and ``Projector``, infeasible targets moved to the feasible shape
  that keeps the tip (``feasibility_box``, ``feasibility_solve``: the solvers);
- ``jamming``: the jamming lock.

A newcomer opens ``controller`` first.
"""

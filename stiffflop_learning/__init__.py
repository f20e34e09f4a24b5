"""Learning from demonstration for STIFF-FLOP (Malekzadeh, Calinon et al. 2014).

The numerical core is numpy/scipy only (never mujoco):

- ``GMM`` (eq. 2) and ``gmr`` (eq. 3): Gaussian mixture model and regression.
- ``DSGMR`` (eqs. 1, 4): surface attractors over time t and arm-index s.
- ``policy_from_gmm`` / ``gmm_from_policy``: the GMM <-> policy vector used for self-refinement.
- ``RWRSearch`` (eq. 5): reward-weighted regression in the goal-policy space, with its
  hyper-parameters in one ``RWRSettings``.

The octopus data and retargeting live in ``stiffflop_learning.octopus``,
``stiffflop_learning.surfaces`` and ``stiffflop_learning.retarget`` (imported by name, not here).
A newcomer opens ``pipeline`` first: the demonstration and its goal, built from all of these.
"""

from stiffflop_learning.dsgmr import (
    DSGMR,
    attractor_surfaces,
    critical_damping,
    integrate_attractor,
)
from stiffflop_learning.gmm import GMM
from stiffflop_learning.gmr import gmr
from stiffflop_learning.policy import PolicyTemplate, gmm_from_policy, policy_from_gmm
from stiffflop_learning.rwr import RWRSearch, RWRSettings
from stiffflop_learning.rwr_regression import reward_from_distances

__all__ = [
    "DSGMR",
    "GMM",
    "PolicyTemplate",
    "RWRSearch",
    "RWRSettings",
    "attractor_surfaces",
    "critical_damping",
    "gmm_from_policy",
    "gmr",
    "integrate_attractor",
    "policy_from_gmm",
    "reward_from_distances",
]

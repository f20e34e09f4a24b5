"""The arm's observation and the reach reward from rows of MuJoCo arrays, with a batch axis.

One implementation serves the single environments (``suite``: a batch of one, the rows of
their ``MjData``) and the vector one (``vector.BatchedReach``: the rows of a
``mujoco.batch.Batch``).  Every operation is elementwise along the batch axis (the 3 x 3
products written out as sums, the slides summed in a fixed order, no BLAS call or reduction
whose order could depend on the batch's size), so arm i's numbers are the same to the bit
whatever the batch around it: what makes the vector environment equal to N single ones.

Inputs, for n arms: ``qpos`` (n, nq), ``ctrl`` (n, nu), ``site_xpos`` (n, nsite, 3),
``site_xmat`` (n, nsite, 9), as ``MjData`` or ``Batch.bind`` give them.
"""

from __future__ import annotations

import numpy as np
from dm_control.utils import rewards

from stiffflop_sim.physics.layout import ArmLayout

__all__ = ["arm_observation", "reach_reward", "to_base"]


def to_base(site_xpos: np.ndarray, site_xmat: np.ndarray, layout: ArmLayout, points) -> np.ndarray:
    """World points (n, ..., 3) in each arm's base frame: R^T (x - o), (n, ..., 3)."""
    origin = site_xpos[:, layout.base_site]  # (n, 3)
    rot = site_xmat[:, layout.base_site]  # (n, 9), row-major R
    extra = (slice(None),) + (None,) * (np.ndim(points) - 2)
    d = points - origin[extra]
    # (R^T d)_i = sum_j R_ji d_j
    columns = [
        rot[:, i][extra] * d[..., 0]
        + rot[:, 3 + i][extra] * d[..., 1]
        + rot[:, 6 + i][extra] * d[..., 2]
        for i in range(3)
    ]
    return np.stack(columns, axis=-1)


def arm_observation(layout: ArmLayout, qpos, ctrl, site_xpos, site_xmat) -> dict:
    """``module_states`` (n, 3K) [L, alpha, beta] per module, ``tip`` (n, 3) m in the base
    frame and ``pressures`` (n, 3K), the commanded chamber pressures over p_max."""
    tip = to_base(site_xpos, site_xmat, layout, site_xpos[:, layout.tip_site])
    base = site_xmat[:, layout.module_base_sites]  # (n, K, 9)
    end = site_xmat[:, layout.module_tip_sites]
    # the third column of R_base^T R_tip: r_i3 = sum_c R_base[c, i] R_tip[c, 2]
    r13, r23, r33 = (
        base[..., i] * end[..., 2] + base[..., 3 + i] * end[..., 5] + base[..., 6 + i] * end[..., 8]
        for i in range(3)
    )
    # L0 + the slides, summed in link order (a cumulative sum is sequential; ``sum`` would
    # pick its order by the array's shape, so arm i's last bit would depend on n)
    length = layout.rest_length + np.cumsum(qpos[:, layout.slide_qpos], axis=-1)[..., -1]
    sin_beta = np.hypot(r13, r23)
    alpha = np.where(sin_beta > 0.0, np.arctan2(r23, r13), 0.0)  # kinematics.cc_from_rotation
    beta = np.arctan2(sin_beta, r33)
    states = np.stack([length, alpha, beta], axis=-1).reshape(len(qpos), -1)
    pressures = ctrl[:, layout.chamber_ctrl] / layout.max_pressure.reshape(-1)
    return {"module_states": states, "tip": tip, "pressures": pressures}


def reach_reward(tip: np.ndarray, target: np.ndarray, tolerance: float, margin: float):
    """(distances (n,) m, rewards (n,)): ``rewards.tolerance(|target - tip|, bounds=(0,
    tolerance), margin)``, Gaussian, elementwise."""
    d = target - tip
    distance = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])
    return distance, rewards.tolerance(distance, bounds=(0.0, tolerance), margin=margin)

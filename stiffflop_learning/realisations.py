"""Several demonstrations of one motion: the octopus reach with other timings and noise.

The paper's idea of stiffness from variability (``stiffflop_learning.stiffness``) needs the
spread of several demonstrations of one movement, not the spread of one model around one
recording.  An octopus repeating a reach starts it a little earlier or later and is tracked
with fresh noise each time; ``reach_realisations`` makes such a set from the synthetic reach
(``octopus.generate_reach``):

- timing: the movement of realisation i is the reach shifted by a_i in normalised time
  (t -> clip(t + a_i, 0, 1), a_i uniform in [-``timing``, ``timing``]): the arm is held at its
  start or end pose for the shifted part.  A shift moves every point by its speed times a_i,
  so the realisations disagree most where the arm moves fastest;
- noise: i.i.d. Gaussian tracking noise of ``noise_std`` m on every coordinate.

All realisations come from one ``numpy.random.default_rng(seed)``: the same seed gives
bit-identical recordings.  Pure numpy; no robot numbers of its own.
"""

from __future__ import annotations

import numpy as np

from stiffflop_learning import octopus

__all__ = ["DENSE_FRAMES", "reach_realisations"]

DENSE_FRAMES = 401  # the reach is sampled this finely, then each shifted movement from it


def reach_realisations(
    count: int,
    *,
    timing: float,
    noise_std: float,
    seed: int,
    n_frames: int = 100,
    n_points: int = 100,
) -> np.ndarray:
    """``count`` recordings (count, n_frames, n_points, 3) m of the octopus reach, each shifted
    in time and tracked with noise (module docstring)."""
    if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 2:
        raise ValueError(f"count={count!r}; a spread needs an integer >= 2 demonstrations")
    if not (np.isfinite(timing) and 0.0 <= timing < 0.5):
        raise ValueError(f"timing={timing!r}; allowed: 0 <= timing < 0.5 of the movement")
    if not (np.isfinite(noise_std) and noise_std >= 0.0):
        raise ValueError(f"noise_std={noise_std!r} m; must be finite and >= 0")
    dense = octopus.generate_reach(n_points, DENSE_FRAMES)
    grid = np.linspace(0.0, 1.0, DENSE_FRAMES)
    t = np.linspace(0.0, 1.0, n_frames)
    rng = np.random.default_rng(seed)
    shifts = rng.uniform(-timing, timing, count)
    out = np.empty((count, n_frames, n_points, 3))
    for i, shift in enumerate(shifts):
        # frame positions in the dense reach, linearly between its frames
        where = np.interp(np.clip(t + shift, 0.0, 1.0), grid, np.arange(DENSE_FRAMES))
        low = np.minimum(np.floor(where).astype(int), DENSE_FRAMES - 2)
        weight = (where - low)[:, None, None]
        frames = (1.0 - weight) * dense[low] + weight * dense[low + 1]
        out[i] = frames + rng.normal(0.0, noise_std, frames.shape)
    return out

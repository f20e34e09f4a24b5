"""The pressure-feasible workspace: how close can the tip get to a point, statically?

A module target [L, alpha, beta] is *feasible* when the controller holds it without moving it:
inside the hard limits (L0 <= L <= 1.8 L0, beta <= 2 pi / 3), within the largest bend the
chambers produce, and with every chamber pressure, gravity feed-forward included, inside
[0, (1 - margin) p_max] (``CCController.make_feasible``).  ``closest_reachable_tip`` minimises
the distance from the CC tip of the *projected* target, ``tip(make_feasible(cc))``, to a point
over both modules' variables (Nelder-Mead from several starts), so a distance of 0 (below
``REACHED``) means a static pose the controller accepts unchanged puts the tip there.  The CC
tip of a feasible target is where the physics puts it (static tip error: median 0.002 mm, see
the README).

``stiffflop_learning.experiment.goals.goal_reachability`` applies it to the octopus goals, to choose
the octopus-to-robot scaling (``scripts/goal_workspace.py``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.optimize import minimize

from stiffflop_sim.control.controller import CCController
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.kinematics import cc as kinematics

__all__ = [
    "REACHED",
    "ClosestTip",
    "closest_reachable_tip",
    "default_starts",
    "pressure_workspace",
]

# Nelder-Mead settings: targets in m and rad, distances in m.  They stop within ~0.01 mm of a
# reachable point (measured: 0.004-0.011 mm for the three octopus goals), well below the
# physics' tip tracking error (sweep RMS 0.7 mm); ``REACHED`` is the matching threshold.
REACHED = 5e-5  # m: a distance below this counts as reached
NM_OPTIONS = {"maxiter": 3000, "xatol": 1e-6, "fatol": 1e-7}


@dataclasses.dataclass(frozen=True)
class ClosestTip:
    """Closest reachable tip to ``target`` (3,) m: ``distance`` m, the feasible module targets
    ``cc`` (K, 3) that reach ``tip`` (3,) m."""

    target: np.ndarray
    distance: float
    cc: np.ndarray
    tip: np.ndarray


def default_starts(rest_length: float, n_modules: int = 2, n_azimuth: int = 5) -> list:
    """Start poses (K, 3): every module at 1.4 L0 bent by 1 rad, azimuths spread over 2 pi."""
    starts = []
    for alpha in np.linspace(-np.pi, np.pi, n_azimuth, endpoint=False):
        starts.append(np.tile([1.4 * rest_length, alpha, 1.0], (n_modules, 1)))
    return starts


def closest_reachable_tip(controller, target, starts) -> ClosestTip:
    """Minimise |tip(make_feasible(cc)) - target| over cc (K, 3) from each start (K, 3).

    The starts are tried in order and the search stops as soon as a pose comes within
    ``REACHED / 10`` of the target: the distance is a cone at 0, where Nelder-Mead's own
    tolerances take thousands of steps more to say 0 (a later start could only find another
    pose at distance 0).
    """
    target = np.asarray(target, dtype=float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise UserInputError(f"target must be a finite (3,) point in m; got shape {target.shape}")
    starts = [np.asarray(s, dtype=float) for s in starts]
    if not starts:
        raise UserInputError("closest_reachable_tip needs at least one start pose")
    shape = starts[0].shape
    for start in starts:
        if start.shape != shape or start.ndim != 2 or shape[1] != 3:
            raise UserInputError(f"start poses must all be (K, 3); got {start.shape} and {shape}")
        if not np.all(np.isfinite(start)):
            raise UserInputError("start poses must be finite")

    def feasible(x):
        return controller.make_feasible(x.reshape(1, *shape))[0][0]

    def distance(x):
        return float(np.linalg.norm(kinematics.tip_pose(feasible(x))[0] - target))

    def stop_when_reached(intermediate_result):
        if intermediate_result.fun < 0.1 * REACHED:
            raise StopIteration

    best = None
    for start in starts:
        result = minimize(
            distance,
            start.ravel(),
            method="Nelder-Mead",
            options=NM_OPTIONS,
            callback=stop_when_reached,
        )
        if best is None or result.fun < best.fun:
            best = result
        if best.fun < REACHED:
            break
    cc = feasible(best.x)
    return ClosestTip(target, float(best.fun), cc, kinematics.tip_pose(cc)[0])


def _nan_as_none(values: np.ndarray) -> list:
    """A nested list of ``values`` with NaN as None (JSON has no NaN)."""
    return [_nan_as_none(v) if np.ndim(v) else (None if np.isnan(v) else float(v)) for v in values]


def pressure_workspace(controller: CCController) -> dict:
    """The real limits of ``controller``'s arm, as ``model --describe`` states them (each
    value with its unit and source): the allowed pressure band, the largest bend that some
    length holds in every bending direction, and the lengths each module holds straight, at
    pi/3 and at that bend (gravity aside: the chamber map's statics)."""
    ctl = controller
    limits = ctl.limits
    # the largest bend that some length holds in every bending direction (bisection)
    low, high = 0.0, float(limits.bend_cap.min())
    for _ in range(30):
        middle = 0.5 * (low + high)
        low, high = (
            (middle, high)
            if np.isfinite(limits.length_range(ctl.map, middle)).all()
            else (low, middle)
        )
    ranges = {
        "length_range_straight_m": (0.0, "equal chamber pressures in the band"),
        "length_range_at_pi_over_3_m": (np.pi / 3, "every bending direction in the band"),
        "length_range_at_largest_bend_m": (low, "every bending direction in the band"),
    }
    out = {
        "pressure_band_Pa": {
            "value": [float(limits.lo.min()), float(limits.hi.max())],
            "unit": "Pa",
            "source": "5 % of p_max kept free at each end for feedback (ControllerGains)",
        },
        "largest_bend_all_directions_rad": {
            "value": low,
            "unit": "rad",
            "source": "the largest beta at which some length holds every alpha in the band",
        },
    }
    for name, (beta, how) in ranges.items():
        out[name] = {
            "value": _nan_as_none(limits.length_range(ctl.map, beta)),
            "unit": "m",
            "source": f"per module, gravity aside: {how} (chamber map)",
        }
    betas = np.radians(np.arange(0.0, 121.0, 10.0))  # the papers' box: beta <= 120 deg
    region = [limits.length_range(ctl.map, float(b)) for b in betas]
    out["feasible_region"] = {
        "value": [
            {"beta_rad": float(b), "length_range_m": _nan_as_none(r)}
            for b, r in zip(betas, region, strict=True)
        ],
        "unit": "rad, m",
        "source": "per module, gravity aside: for each bend of the papers' box (0 to 120 deg, "
        "Malekzadeh et al. 2014), the lengths that hold every bending direction with pressures "
        "in the band (chamber map; null: none); the box asks L0 <= L <= 1.8 L0 at each",
    }
    return out

"""How far the demonstration's goals lie from the robot's pressure-feasible static workspace.

``goals_to_workspace`` applies ``stiffflop_sim.probes.workspace.closest_reachable_tip`` to the three
goals (the tips at t = 0.2, 0.5, 1) of one robot-scaled demonstration; ``goal_reachability``
does it for a range of octopus-to-robot scalings (``pipeline.scale_recording(robot_length=...)``):
the experiment's scaling (``ExperimentConfig.robot_length``) is chosen so that every goal of
the built-in reach lies inside that workspace (``scripts/goal_workspace.py``), and the report
states the distances of the goals of whatever demonstration it ran (``task.goal_workspace``).
"""

from __future__ import annotations

import numpy as np

from stiffflop_learning import pipeline, retarget, surfaces
from stiffflop_sim.probes import workspace

__all__ = ["goal_reachability", "goal_to_workspace", "goals_to_workspace"]


def goals_to_workspace(controller, points, *, extra_starts: bool = True) -> dict:
    """The goals of the scaled demonstration ``points`` (N_T, n_s, 3) m and their distance to
    the workspace of ``controller``'s arm.

    Returns {"goal_m" (3, 3), "distance_m" (3,), "cc" (3, K, 3)}.  Starts: the retargeted
    demonstration at that goal time, plus (with ``extra_starts``) ``default_starts``.
    """
    points = np.asarray(points, dtype=float)
    t = np.linspace(0.0, 1.0, points.shape[0])
    nodes = [int(np.argmin(np.abs(t - g))) for g in pipeline.GOAL_TIMES]
    rest = float(np.mean(controller.map.rest_length))
    n_modules = controller.layout.n_modules
    angles, offsets = surfaces.to_surfaces(points)
    cc_demo = retarget.to_modules(
        angles,
        offsets,
        n_modules,
        rest_length=rest,
        max_elongation=controller.max_elongation,
        max_beta=controller.max_beta,
        clip=True,
    )
    goal = pipeline.goal_from_tip_path(points[:, -1], t).reshape(-1, 3)
    reaches = []
    for node, point in zip(nodes, goal, strict=True):
        starts = [cc_demo[node]] + (
            workspace.default_starts(rest, n_modules) if extra_starts else []
        )
        reaches.append(workspace.closest_reachable_tip(controller, point, starts))
    return {
        "goal_m": goal,
        "distance_m": np.array([r.distance for r in reaches]),
        "cc": np.stack([r.cc for r in reaches]),
    }


def goal_to_workspace(controller, goal, cc_demo) -> np.ndarray:
    """The distance (3,) m of each tip of a 9-D goal to the workspace of ``controller``'s arm,
    each searched from the demonstration's module variables at its goal time (``cc_demo``
    (n_t, K, 3) on ``linspace(0, 1, n_t)``, e.g. ``Demonstration.cc_retargeted``): a goal
    near the demonstration's is found from there in a few seconds, where the generic starts
    of ``workspace.default_starts`` take tens and may miss it."""
    cc_demo = np.asarray(cc_demo, dtype=float)
    t = np.linspace(0.0, 1.0, cc_demo.shape[0])
    nodes = [int(np.argmin(np.abs(t - g))) for g in pipeline.GOAL_TIMES]
    points = np.asarray(goal, dtype=float).reshape(3, 3)
    return np.array(
        [
            workspace.closest_reachable_tip(controller, point, [cc_demo[node]]).distance
            for node, point in zip(nodes, points, strict=True)
        ]
    )


def goal_reachability(
    controller, robot_lengths, *, raw=None, extra_starts: bool = True
) -> list[dict]:
    """For each octopus-to-robot scaling: the goals and their distance to the workspace.

    ``raw`` (T, N, 3) m: the recording (default: the built-in octopus reach).  Returns one dict
    per robot length: {"robot_length_m", "goal_m" (3, 3), "distance_m" (3,), "cc" (3, K, 3)}.
    """
    rows = []
    for robot_length in robot_lengths:
        if raw is None:
            points = pipeline.scaled_reach(float(robot_length))
        else:
            points = pipeline.scale_recording(raw, float(robot_length))
        row = goals_to_workspace(controller, points, extra_starts=extra_starts)
        rows.append({"robot_length_m": float(robot_length), **row})
    return rows

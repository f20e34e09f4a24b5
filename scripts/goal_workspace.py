"""Octopus-to-robot scaling study: which arm lengths put every octopus goal within reach?

The octopus reach is rescaled so that its arm length at t = 0 is ``robot_length``
(``stiffflop_learning.octopus.preprocess``).  For each robot length in the scan, the three goal tips
(t = 0.2, 0.5, 1) are compared with the pressure-feasible static workspace of the robot
(``stiffflop_sim.probes.workspace.closest_reachable_tip``: Nelder-Mead over both modules'
[L, alpha, beta] through the controller's feasibility projection, from the retargeted pose and
5 more starts).  A distance of 0 mm (below ``workspace.REACHED``, 0.05 mm) means a pose the
controller holds unchanged reaches the goal.

Too short an arm and the curled t = 0.2 pose needs a bend that only comes with more elongation than
that length allows; too long and the extended t = 1 pose needs more than the pressure limit's
elongation.  ``ExperimentConfig().robot_length`` (``stiffflop_learning.experiment.config``) is the
middle of the interval where all three goals are reachable.

Usage: ``python scripts/goal_workspace.py [--out DIR] [--lengths a,b,...]``.  Writes
``goal_workspace.json`` and ``goal_workspace.png`` into ``--out`` (default ``results/studies/``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from stiffflop_learning import pipeline  # noqa: E402
from stiffflop_learning.experiment.config import ExperimentConfig  # noqa: E402
from stiffflop_learning.experiment.goals import goal_reachability  # noqa: E402
from stiffflop_sim.atomic import atomic_write  # noqa: E402
from stiffflop_sim.control.controller import CCController  # noqa: E402
from stiffflop_sim.model import generator as model
from stiffflop_sim.model import resources
from stiffflop_sim.probes import workspace  # noqa: E402

DEFAULT_LENGTHS = (0.105, 0.110, 0.1125, 0.115, 0.118, 0.1225, 0.125, 0.130)


def _plot(path: Path, rows: list[dict]) -> None:
    lengths = 1e3 * np.array([r["robot_length_m"] for r in rows])
    distances = 1e3 * np.array([r["distance_m"] for r in rows])
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for i, t in enumerate(pipeline.GOAL_TIMES):
        ax.plot(lengths, distances[:, i], "o-", label=f"goal at t = {t:g}")
    ax.axvline(1e3 * ExperimentConfig().robot_length, color="k", ls="--", lw=1, label="default")
    ax.set_xlabel("octopus arm length after scaling (mm)")
    ax.set_ylabel("distance to the feasible workspace (mm)")
    ax.legend()
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"))
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("results/studies"))
    parser.add_argument(
        "--lengths",
        type=lambda text: [float(v) for v in text.split(",")],
        default=list(DEFAULT_LENGTHS),
        help="robot lengths in m, comma separated",
    )
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    # the per-module projection: the same feasible set, cheaper inside Nelder-Mead
    controller = CCController(model.load_model(resources.SCENE_XML), feasibility="module")
    start = time.perf_counter()
    rows = goal_reachability(controller, args.lengths)
    for row in rows:
        mm = ", ".join(f"{1e3 * d:.2f}" for d in row["distance_m"])
        print(f"robot length {1e3 * row['robot_length_m']:.1f} mm: distances {mm} mm")
    reachable = [r["robot_length_m"] for r in rows if np.all(r["distance_m"] < workspace.REACHED)]
    out = {
        "goal_times": list(pipeline.GOAL_TIMES),
        "pressure_margin": controller.gains.pressure_margin,
        "default_robot_length_m": ExperimentConfig().robot_length,
        "reachable_robot_lengths_m": reachable,
        "rows": [
            {
                "robot_length_m": r["robot_length_m"],
                "goal_mm": (1e3 * r["goal_m"]).tolist(),
                "distance_mm": (1e3 * r["distance_m"]).tolist(),
                "cc": r["cc"].tolist(),
            }
            for r in rows
        ],
        "wall_time_s": time.perf_counter() - start,
    }
    text = json.dumps(out, indent=2) + "\n"
    atomic_write(args.out / "goal_workspace.json", lambda tmp: Path(tmp).write_text(text))
    _plot(args.out / "goal_workspace.png", rows)
    print(f"all three goals reachable for robot lengths {reachable} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())

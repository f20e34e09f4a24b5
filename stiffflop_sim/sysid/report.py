"""What ``stiffflop identify`` writes: the robot file, the numbers, and the figure.

- ``identified.toml``: the start arm with the fitted values, every value resolved
  (``robot_file.write_robot_file``), for ``stiffflop model --params``;
- ``identification.json``: each fitted parameter under its ``describe`` key as ``{"value",
  "low", "high"}`` (the 95 % interval, SI units) with its unit and start value, and the tip
  residual's RMS before and after the fit (mm);
- ``tip_paths.png``: per experiment, the measured tip against the simulated one before and
  after the fit, each axis over time.
"""

from __future__ import annotations

import pathlib

from stiffflop_sim.atomic import atomic_write, atomic_write_json
from stiffflop_sim.params import describe
from stiffflop_sim.robot_file import write_robot_file

__all__ = ["OUT_FILES", "write"]

OUT_FILES = ("identified.toml", "identification.json", "tip_paths.png")


def write(folder: pathlib.Path, result, experiments, keys) -> None:
    """The three files of ``OUT_FILES`` in ``folder`` (checked by the caller)."""
    folder = pathlib.Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    units = describe(result.params)
    write_robot_file(
        result.params,
        folder / "identified.toml",
        header="Identified by stiffflop identify (identification.json: the 95 % intervals).\n"
        f"Fitted: {', '.join(keys)}.",
    )
    blob = {key: {**entry, "unit": units[key]["unit"]} for key, entry in result.values.items()}
    blob["residual_rms_mm"] = {"before": result.rms_before, "after": result.rms_after}
    blob["experiments"] = [
        {"name": exp.name, "samples": int(exp.t.size), "duration_s": float(exp.t[-1] - exp.t[0])}
        for exp in experiments
    ]
    blob["rollouts"] = result.evaluations * len(experiments)
    atomic_write_json(folder / "identification.json", blob)
    _figure(folder / "tip_paths.png", result, experiments)


def _figure(path: pathlib.Path, result, experiments) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        len(experiments), 3, figsize=(12, 2.6 * len(experiments)), squeeze=False
    )
    for row, (exp, before, after) in enumerate(
        zip(experiments, result.tips_before, result.tips_after, strict=True)
    ):
        for axis, name in enumerate("xyz"):
            ax = axes[row, axis]
            ax.plot(exp.t, exp.tip[:, axis] * 1e3, ".", ms=2, color="k", label="measured")
            ax.plot(exp.t, before[:, axis] * 1e3, "--", color="tab:gray", label="start")
            ax.plot(exp.t, after[:, axis] * 1e3, "-", color="tab:red", label="identified")
            ax.set_title(f"{exp.name}: tip {name}", fontsize=9)
            ax.set_xlabel("t (s)")
            ax.set_ylabel(f"{name} (mm)")
    axes[0, 0].legend(fontsize=8)
    rms = f"tip RMS {result.rms_before:.3f} mm -> {result.rms_after:.3f} mm"
    fig.suptitle(f"measured vs simulated tip (m1_base frame); {rms}", fontsize=10)
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=100, format="png"))
    plt.close(fig)

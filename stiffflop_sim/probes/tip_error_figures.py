"""The figures of ``stiffflop tip-errors`` (matplotlib, Agg backend: headless).

- ``static_errors.png``: histogram of the static final tip errors (mm), one per random
  feasible target held for ``hold`` s (``tip_errors.static_tip_errors``), on log-spaced bins:
  the errors span several decades, so linear bins would put nearly all in the first one.
  Median and 95th percentile are marked.
- ``sweep_error.png``: the dynamic sweep's tip error |tip - tip_target| (mm) against time (s).
- ``sweep_paths.png``: target and measured tip paths of the sweep in the x-y and x-z planes of
  the robot base frame (mm).  The base frame's z axis points down in the world (the arm hangs
  from its mount; models/stiffflop/README.md, "Frames"), so the x-z panel draws +z
  downwards, and the x-y panel is seen from below, with +z towards the viewer.  The x-z
  panel keeps equal aspect unless z spans too little to read; then z is stretched and the
  panel says by how much.

Every file is written with ``atomic.atomic_write``: a kill leaves the old figure or the new.
"""

from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from stiffflop_sim.atomic import atomic_write  # noqa: E402

__all__ = ["log_bins", "write_tip_error_figures"]

DPI = 110  # about 800 px wide at the sizes below, as the experiment's figures
BINS_PER_DECADE = 5  # a 100-target histogram over ~3 decades: about 7 errors per bin
P_HIGH = 95.0  # the percentile the report's JSON gives besides the median ("p95")
# sweep_paths.png is laid out in inches: the panels share x and their heights follow the data
# at equal aspect, so that nothing is left between them
PANEL_WIDTH_IN = 5.0  # the sweep's ~120 mm circle at about 3 pt per mm
LEFT_IN, RIGHT_IN = 1.0, 0.2  # the y / z tick labels and axis labels; a little air
GAP_IN = 0.15  # between the panels, which share the x axis: no labels in between
TOP_IN, BOTTOM_IN = 0.95, 0.9  # the two-line title and panel title; the x labels and legend
PAD_FRACTION = 0.06  # room round the paths, as a fraction of the larger span
MIN_SIDE_HEIGHT_IN = 1.8  # the x-z panel's least height: its tick labels and note fit
Z_PAD_FRACTION = 0.4  # a stretched x-z panel: room above the paths for its note
Z_PAD_MIN_MM = 0.5  # and some room if z does not move at all


def log_bins(values_mm: np.ndarray) -> np.ndarray:
    """Bin edges (mm) ``BINS_PER_DECADE`` per decade, whole decades covering ``values_mm``.

    Raises ``ValueError`` if a value is not finite and positive: a log axis cannot show it.
    """
    values = np.asarray(values_mm, dtype=float)
    if values.size == 0 or not np.all(np.isfinite(values) & (values > 0)):
        raise ValueError(
            f"tip errors must be finite and > 0 mm for a log histogram; got {values.size} "
            f"values, min {np.min(values) if values.size else 'n/a'}"
        )
    low = np.floor(np.log10(values.min()))
    high = max(np.ceil(np.log10(values.max())), low + 1)  # at least one decade
    return np.logspace(low, high, int(round((high - low) * BINS_PER_DECADE)) + 1)


def _save(fig, path: pathlib.Path) -> pathlib.Path:
    """Write ``fig`` as PNG atomically and close it."""
    try:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=DPI, format="png"))
    finally:
        plt.close(fig)
    return path


def _plot_static(path: pathlib.Path, errors_mm: np.ndarray) -> pathlib.Path:
    fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
    ax.hist(errors_mm, bins=log_bins(errors_mm), color="tab:blue", alpha=0.8, edgecolor="white")
    median, high = np.median(errors_mm), np.percentile(errors_mm, P_HIGH)
    ax.axvline(median, color="black", linewidth=2, label=f"median {median:.2g} mm")
    ax.axvline(high, color="tab:red", linewidth=2, linestyle="--", label=f"p95 {high:.2g} mm")
    ax.set_xscale("log")
    ax.set_xlabel("final tip error (mm, log scale)")
    ax.set_ylabel("targets (-)")
    ax.set_title(
        f"Static tip error: {errors_mm.size} random feasible targets, max {errors_mm.max():.2g} mm"
    )
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return _save(fig, path)


def _plot_sweep_error(path: pathlib.Path, record) -> pathlib.Path:
    error_mm = 1e3 * np.linalg.norm(record.tip - record.tip_target, axis=-1)
    rms = float(np.sqrt(np.mean(error_mm**2)))
    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    ax.plot(record.time, error_mm, color="tab:blue", linewidth=1.5, label="|tip - target|")
    ax.axhline(rms, color="0.3", linestyle="--", label=f"RMS {rms:.2f} mm")
    ax.set_xlabel("time (s, after the settle at the first target)")
    ax.set_ylabel("tip error (mm)")
    ax.set_ylim(bottom=0.0)  # a distance
    ax.set_title(f"Dynamic sweep: tip error, max {error_mm.max():.2f} mm")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    return _save(fig, path)


def _plot_sweep_paths(path: pathlib.Path, record) -> pathlib.Path:
    target, tip = 1e3 * record.tip_target, 1e3 * record.tip
    both = np.concatenate([target, tip])
    low, high = both.min(axis=0), both.max(axis=0)
    pad = PAD_FRACTION * float(np.max(high - low))
    low, high = low - pad, high + pad
    scale = PANEL_WIDTH_IN / (high[0] - low[0])  # inches per mm at equal aspect
    plan_h = (high[1] - low[1]) * scale  # the x-y panel (top) at equal aspect
    # the x-z panel (bottom): equal aspect too, unless z barely moves (the sweep's z spans a
    # few mm against its 190 mm circle); then z gets a readable height, its own margin, and
    # the panel says how much it is stretched
    stretch = 1.0
    if (high[2] - low[2]) * scale < MIN_SIDE_HEIGHT_IN:
        z_span = float(both[:, 2].max() - both[:, 2].min())
        z_pad = max(Z_PAD_FRACTION * z_span, Z_PAD_MIN_MM)
        low[2], high[2] = both[:, 2].min() - z_pad, both[:, 2].max() + z_pad
        stretch = MIN_SIDE_HEIGHT_IN / ((high[2] - low[2]) * scale)
    heights = [plan_h, (high[2] - low[2]) * scale * stretch]
    fig_w = LEFT_IN + PANEL_WIDTH_IN + RIGHT_IN
    fig_h = TOP_IN + sum(heights) + GAP_IN + BOTTOM_IN
    fig = plt.figure(figsize=(fig_w, fig_h))
    top_box = (BOTTOM_IN + heights[1] + GAP_IN) / fig_h
    plan = fig.add_axes((LEFT_IN / fig_w, top_box, PANEL_WIDTH_IN / fig_w, heights[0] / fig_h))
    side = fig.add_axes(
        (LEFT_IN / fig_w, BOTTOM_IN / fig_h, PANEL_WIDTH_IN / fig_w, heights[1] / fig_h),
        sharex=plan,
    )
    for ax, j in ((plan, 1), (side, 2)):
        ax.plot(
            target[:, 0], target[:, j], color="0.3", linewidth=2, label="target (CC kinematics)"
        )
        ax.plot(tip[:, 0], tip[:, j], color="tab:red", linewidth=1, label="measured tip")
        ax.plot(tip[0, 0], tip[0, j], "o", color="tab:red", markersize=6, label="start")
        ax.grid(alpha=0.3)
    plan.set_aspect("equal")
    side.set_aspect(stretch)
    plan.set_ylim(low[1], high[1])
    plan.set_ylabel("y (mm), base frame")
    plan.tick_params(labelbottom=False)
    plan.set_title("x-y plane, seen from below (+z towards the viewer)", fontsize=10)
    side.set_xlim(low[0], high[0])
    side.set_ylim(high[2], low[2])  # inverted: +z (down in the world) points down
    side.set_ylabel("z (mm), base frame:\npoints down in the world")
    side.set_xlabel("x (mm), base frame")
    side_title = "x-z plane" if stretch == 1.0 else f"x-z plane, z stretched x{stretch:.2g}"
    side.text(
        0.01,
        0.96,
        side_title,
        transform=side.transAxes,
        va="top",
        fontsize=10,
        zorder=6,
        bbox={"boxstyle": "round,pad=0.15", "facecolor": "white", "edgecolor": "none"},
    )
    fig.legend(
        *plan.get_legend_handles_labels(),
        loc="lower center",
        bbox_to_anchor=(0.5, 0.0),
        ncols=3,
        fontsize=8,
        frameon=False,
    )
    fig.suptitle(
        "Dynamic sweep: target and measured tip paths\n"
        "the arm hangs from its mount: +z points down in the world and is drawn down",
        fontsize=10,
        y=1 - 0.08 / fig_h,  # just below the top edge
        va="top",
    )
    return _save(fig, path)


def write_tip_error_figures(
    out_dir: pathlib.Path, static_errors_mm: np.ndarray, sweep_record
) -> list[pathlib.Path]:
    """Write static_errors.png, sweep_error.png and sweep_paths.png into ``out_dir``.

    ``static_errors_mm`` (n,): final tip errors (mm), finite and > 0; ``sweep_record``: the
    sweep's ``record.RunRecord`` (``time`` (N,) s, ``tip`` and ``tip_target`` (N, 3) m, base
    frame).  Returns the paths written, in that order.
    """
    out_dir = pathlib.Path(out_dir)
    errors = np.asarray(static_errors_mm, dtype=float).ravel()
    log_bins(errors)  # refuse values a log axis cannot show before anything is written
    if len(sweep_record.time) < 2:
        raise ValueError(f"sweep record has {len(sweep_record.time)} steps; need at least 2")
    return [
        _plot_static(out_dir / "static_errors.png", errors),
        _plot_sweep_error(out_dir / "sweep_error.png", sweep_record),
        _plot_sweep_paths(out_dir / "sweep_paths.png", sweep_record),
    ]

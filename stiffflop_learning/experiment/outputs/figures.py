"""The experiment's figures (matplotlib, Agg backend: headless).

- ``plot_convergence`` (paper Fig. 13): the best-so-far reward per iteration across runs.
- ``plot_tips`` (paper Fig. 11): the demonstration's arm and tip path (the octopus for the
  built-in motion, else the recording by its file name: ``demonstration_name``), robot tip
  before and after refinement, the three goal points, in the y-z (reach) plane and the x-z
  plane, mm.  Its tip curves take Okabe and Ito's colour-blind-safe colours and each its own
  line style (``TIP_STYLES``): they stay apart in every colour vision and in greyscale.
- ``plot_sample_efficiency``: best-so-far reward vs rollouts, RWR vs CMA-ES.

Across runs the figures draw the median curve and the ``BAND_PERCENTILES`` band
(``percentile_band``), not mean +- std: a reward lies in [0, 1], and so does every
percentile of rewards, whereas mean +- std runs past 1 when a few runs lag.  A single run is
drawn as itself, without a band.

The base frame's z axis points down in the world (the arm hangs from its mount; see
models/stiffflop/README.md, "Frames"), so ``plot_tips`` draws +z downwards: down is down.
"""

from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from stiffflop_learning import pipeline  # noqa: E402

__all__ = [
    "TIP_STYLES",
    "demonstration_name",
    "percentile_band",
    "plot_convergence",
    "plot_sample_efficiency",
    "plot_tips",
]

METHOD_LABELS = {"rwr": "RWR (paper, eq. 5)", "cma": "CMA-ES"}
METHOD_COLOURS = {"rwr": "tab:blue", "cma": "tab:orange"}
# CMA-ES thinner and drawn after RWR: where the two curves coincide (both start from the same
# initial rollouts) both stay visible
METHOD_LINEWIDTHS = {"rwr": 3.0, "cma": 1.5}
# the spread of the runs: 10th-90th percentile, so that with the paper's 30 runs the band
# leaves out the 3 best and 3 worst runs at each iteration rather than one outlier's swing
BAND_PERCENTILES = (10.0, 90.0)
DPI = 110  # about 800 px wide at the figure sizes below: readable on screen and in the README
Z_DOWN_LABEL = "z (mm), base frame: points down in the world"
# tips.png is laid out in inches: the panels' height is fixed, their widths follow the data
# at equal aspect, and the margins hold the text round them (sizes for 8-10 pt text)
PANEL_HEIGHT_IN = 5.0  # the 150 mm reach at about 2.4 pt per mm
LEFT_IN = 0.75  # the z tick labels and axis label
GAP_IN = 0.15  # between the panels, which share the z axis: no labels in between
RIGHT_IN = 0.15  # room for the last x tick label of the right panel
TOP_IN = 1.0  # the three-line title and the panel titles
BOTTOM_IN = 1.2  # the x tick labels, the x axis labels and the four-row legend
GOAL_LABEL_OFFSET_PT = 11  # from the goal's centre: clear of its 10 pt circle (s = 90 pt^2)
GOAL_LABEL_PT = 36  # a goal label's reach from its goal: the offset plus "t = 0.5" at 8 pt
MIN_WIDTH_IN = 6.5  # the title's longest line and the legend's two columns fit
# (a recording's long name widens the figure to what its title and legend measure)
TEXT_MARGIN_IN = 0.1  # between the title or the legend and the figure's edges
# tips.png's tip curves: Okabe & Ito's colour-blind-safe palette (black, orange, blue; at least
# 57 CIELAB units apart for normal, protan, deutan and tritan vision) and a line style each
TIP_STYLES = {
    "demonstration": {"color": "black", "linestyle": "-", "linewidth": 2.0, "zorder": 2},
    "refined": {
        "color": "#0072B2",
        "linestyle": "-",
        "linewidth": 1.0,
        "marker": "o",
        "markersize": 3.0,
        "zorder": 3,
    },
    # dashed, over the refined tip: where the two coincide both stay visible
    "imitation": {"color": "#E69F00", "linestyle": "--", "linewidth": 1.8, "zorder": 4},
}
GOAL_COLOUR = "#009E73"  # Okabe & Ito's bluish green: the goals' open circles


def percentile_band(curves) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(low, median, high) across runs of ``curves`` (n_runs, n_points), each (n_points,).

    low and high are the ``BAND_PERCENTILES`` at each point; for one run all three are
    that run.  Percentiles of values in [0, 1] lie in [0, 1].
    """
    curves = np.asarray(curves, dtype=float)
    if curves.ndim != 2 or curves.shape[0] < 1:
        raise ValueError(f"curves of shape {curves.shape}; expected (n_runs >= 1, n_points)")
    low, high = np.percentile(curves, BAND_PERCENTILES, axis=0)
    return low, np.median(curves, axis=0), high


def _runs_phrase(n_runs: int) -> str:
    return "1 run" if n_runs == 1 else f"{n_runs} runs"


def _draw_runs(ax, x, curves: np.ndarray, name: str) -> None:
    """One method's curves: the run itself if there is one, else median and percentile band."""
    colour, label, width = METHOD_COLOURS[name], METHOD_LABELS[name], METHOD_LINEWIDTHS[name]
    if curves.shape[0] == 1:
        ax.plot(x, curves[0], color=colour, linewidth=width, label=label)
        return
    low, mid, high = percentile_band(curves)
    ax.plot(x, mid, color=colour, linewidth=width, label=f"{label}, median")
    lo, hi = (f"{p:g}" for p in BAND_PERCENTILES)
    ax.fill_between(
        x,
        low,
        high,
        color=colour,
        alpha=0.25,
        linewidth=0,
        label=f"{lo}th-{hi}th percentile of runs",
    )


def _finish_reward_axes(ax, report: dict, xlabel: str, title: str) -> None:
    ax.axhline(report["imitation"]["reward"], color="0.3", linestyle="--", label="imitation only")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("best reward so far (-)")
    ax.set_ylim(0.0, 1.0)  # the reward's range (stiffflop_learning.rwr: a mean of exponentials)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")


def _best_curves(report: dict, name: str) -> np.ndarray:
    """(n_runs, iterations + 1): best-so-far reward at each iteration."""
    runs = report["methods"][name]["runs"]
    return np.array([[it["reward"] for it in run["iterations"]] for run in runs])


def plot_convergence(path, report: dict):
    """convergence.png: best-so-far reward per iteration; returns the (closed) figure."""
    fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
    for name in report["methods"]:
        curves = _best_curves(report, name)
        _draw_runs(ax, np.arange(curves.shape[1]), curves, name)
    n_runs, n_initial = report["config"]["runs"], report["config"]["n_initial"]
    _finish_reward_axes(
        ax,
        report,
        f"iteration (one rollout each, after {n_initial} initial rollouts)",
        f"Self-refinement convergence, {_runs_phrase(n_runs)}, {report['evaluator']} rollouts",
    )
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return fig


def plot_sample_efficiency(path, report: dict):
    """sample_efficiency.png: best-so-far reward vs rollouts; returns the (closed) figure."""
    fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
    for name, result in report["methods"].items():
        # a failed rollout (None in the report) scores 0, as it did in the search
        per_rollout = np.array([r["reward_per_rollout"] for r in result["runs"]], dtype=float)
        curves = np.maximum.accumulate(np.nan_to_num(per_rollout), axis=1)
        _draw_runs(ax, np.arange(1, curves.shape[1] + 1), curves, name)
    n_runs = report["config"]["runs"]
    _finish_reward_axes(
        ax,
        report,
        "rollouts (-)",
        f"Sample efficiency at equal budget, {_runs_phrase(n_runs)}, "
        f"{report['evaluator']} rollouts",
    )
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return fig


def _span(values: np.ndarray) -> float:
    return float(np.nanmax(values) - np.nanmin(values))


def demonstration_name(demo: str | None) -> str:
    """What tips.png calls the demonstration ``demo`` (``ExperimentConfig.demo``): a built-in
    motion by its name ("octopus"), a recording file by its file name ("recording my.npz"),
    and "demonstration" where ``demo`` is None (not given)."""
    if demo is None:
        return "demonstration"
    if demo in pipeline.BUILTIN_MOTIONS:
        return str(demo)
    return f"recording {pathlib.PurePath(demo).name}"


def plot_tips(path, demo, imitation, refined, evaluator_name: str, *, demo_name=None):
    """tips.png: the y-z and x-z planes of the base frame, mm; returns the (closed) figure.

    The panels share the z axis, drawn downwards (+z points down in the world), and their
    widths follow their data so that both keep an equal aspect without a gap between them.
    ``demo_name`` names the demonstration in the title and the legend
    (``demonstration_name``: pass ``ExperimentConfig.demo``; None says "demonstration").
    Where the title or the legend would be wider than the figure (a long recording name),
    the figure is drawn again, as wide as they need.
    """
    name = demonstration_name(demo_name)
    fig, texts = _tips_figure(demo, imitation, refined, evaluator_name, name, MIN_WIDTH_IN)
    fig.canvas.draw()
    widest = max(t.get_window_extent().width for t in texts) / fig.dpi + 2 * TEXT_MARGIN_IN
    if widest > fig.get_figwidth():
        plt.close(fig)
        fig, _ = _tips_figure(demo, imitation, refined, evaluator_name, name, widest)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return fig


def _tips_figure(demo, imitation, refined, evaluator_name: str, name: str, min_width_in: float):
    """The figure of ``plot_tips``, at least ``min_width_in`` wide, and its legend and title."""
    planes = (((1, 2), "y-z (reach) plane"), ((0, 2), "x-z plane"))
    arm_times = pipeline.GOAL_TIMES  # the arm's shape where the goals are taken
    arm_frames = [int(round(k * (demo.t.size - 1))) for k in arm_times]
    drawn = [1e3 * demo.points[arm_frames].reshape(-1, 3), 1e3 * demo.tip_path, np.zeros((1, 3))]
    drawn += [1e3 * r.tip_path for r in (imitation, refined) if r.ok]
    everything = np.concatenate(drawn)
    pad = 0.08 * _span(everything[:, 2])  # room round the data for markers and goal labels
    height = _span(everything[:, 2]) + 2 * pad
    scale = PANEL_HEIGHT_IN / height  # inches per mm at equal aspect
    # each panel's x range: its data plus pad plus room for a goal label on either side,
    # widened about its middle if the panels would make the figure narrower than its title
    # and legend (a wider panel, not a gap)
    label_mm = GOAL_LABEL_PT / 72 / scale
    widths = np.array([_span(everything[:, i]) + 2 * (pad + label_mm) for (i, _), _ in planes])
    margins_in = LEFT_IN + GAP_IN + RIGHT_IN
    short_mm = (min_width_in - margins_in) / scale - widths.sum()
    widths = widths + max(short_mm, 0.0) * widths / widths.sum()
    middles = [
        0.5 * (np.nanmin(everything[:, i]) + np.nanmax(everything[:, i])) for (i, _), _ in planes
    ]
    fig_w = widths.sum() * scale + margins_in
    fig_h = PANEL_HEIGHT_IN + TOP_IN + BOTTOM_IN
    fig = plt.figure(figsize=(fig_w, fig_h))
    left, axes = LEFT_IN, []
    for width in widths:  # each panel's box has exactly its data's aspect: no slack, no gap
        box = (left / fig_w, BOTTOM_IN / fig_h, width * scale / fig_w, PANEL_HEIGHT_IN / fig_h)
        axes.append(fig.add_axes(box, sharey=axes[0] if axes else None))
        left += width * scale + GAP_IN
    axes[1].tick_params(labelleft=False)
    demo_tip = 1e3 * demo.tip_path
    goals = 1e3 * demo.goal.reshape(3, 3)
    times_text = ", ".join(f"{k:g}" for k in arm_times)
    for ax, width, middle, ((i, j), plane) in zip(axes, widths, middles, planes, strict=True):
        for n_frame, frame in enumerate(arm_frames):
            arm = 1e3 * demo.points[frame]
            label = f"{name} arm at t = {times_text}" if n_frame == 0 else None
            ax.plot(arm[:, i], arm[:, j], color="0.8", linewidth=3, label=label, zorder=1)
        ax.plot(demo_tip[:, i], demo_tip[:, j], label=f"{name} tip", **TIP_STYLES["demonstration"])
        for rollout, style, label in (
            (imitation, "imitation", "robot tip, imitation only"),
            (refined, "refined", "robot tip, after refinement"),
        ):
            if rollout.ok:
                tip = 1e3 * rollout.tip_path
                ax.plot(tip[:, i], tip[:, j], label=label, **TIP_STYLES[style])
        ax.scatter(
            goals[:, i],
            goals[:, j],
            s=90,
            facecolor="none",
            edgecolor=GOAL_COLOUR,
            linewidth=2,
            label=f"goals, {name} tip at t = {times_text}",
            zorder=5,
        )
        centre = np.nanmean(everything[:, i])
        for value, goal in zip(arm_times, goals, strict=True):
            # the label goes on the goal's outer side, away from the data's middle, and sits
            # on a white box above every curve, so nothing hides it
            outward = 1 if goal[i] >= centre else -1
            ax.annotate(
                f"t = {value:g}",
                (goal[i], goal[j]),
                xytext=(GOAL_LABEL_OFFSET_PT * outward, 0),
                textcoords="offset points",
                ha="left" if outward > 0 else "right",
                va="center",
                fontsize=8,
                zorder=6,
                bbox={"boxstyle": "round,pad=0.15", "facecolor": "white", "edgecolor": "none"},
            )
        ax.plot(0, 0, "ks", markersize=6, label="robot base (mount)")
        ax.set_xlim(middle - 0.5 * width, middle + 0.5 * width)
        ax.set_xlabel(f"{'xyz'[i]} (mm), base frame")
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_title(plane)
    top = np.nanmin(everything[:, 2]) - pad
    axes[0].set_ylim(top + height, top)  # inverted: +z (down in the world) points down
    axes[0].set_ylabel(Z_DOWN_LABEL)
    legend = fig.legend(
        *axes[0].get_legend_handles_labels(),
        loc="lower center",
        bbox_to_anchor=(0.5, 0.0),
        ncols=2,
        fontsize=8,
        frameon=False,
    )
    dist = ", ".join(f"{1e3 * d:.1f}" for d in refined.distances)
    title = fig.suptitle(
        f"{name[:1].upper() + name[1:]} vs STIFF-FLOP tip, {evaluator_name} rollouts\n"
        f"reward: imitation {imitation.reward:.3f}, refined {refined.reward:.3f} "
        f"(tip distances {dist} mm)\n"
        "the arm hangs from its mount: +z points down in the world and is drawn down",
        fontsize=10,
        y=1 - 0.08 / fig_h,  # just below the top edge
        va="top",
    )
    return fig, [legend, title]

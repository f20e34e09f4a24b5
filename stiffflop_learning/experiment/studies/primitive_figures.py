"""primitives.png (the paper's Figure 7 on the physics) and primitives.mp4.

``plot_primitives``: one row per primitive (bend, elongation, combination): the theta_x and the
Delta L surfaces over (t, s), with the attractor Gaussians as 1-std ellipsoids (the combination
draws both primitives' Gaussians, their outputs scaled by the weights about the rest arm) and
black slices at three instants; then the robot in its y-z plane at those instants: the DS-GMR
continuum arm, the CC target of the retargeted modules and the physics, with the tip's path.
The base frame's z axis points down in the world, so +z is drawn downwards.

A 3-D axis puts its label a fixed distance from the axis, whatever the width of its tick
labels, so long ones (-0.005) would run into it: ``plot_primitives`` moves each such label out
(``_clear_axis_labels``) until it clears them.

``write_video``: the three physics runs back to back (``stiffflop_sim.video.render``), each with its
CC target tips at the three instants as markers, labelled with the primitive and the instant in
seconds of the movement ("bend t = 1.00 s"): the unit of the video's clock ("t = 1.00 s"), which
counts each run's seconds from the start of its movement.
"""

from __future__ import annotations

import itertools

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from stiffflop_learning import primitives as prim  # noqa: E402
from stiffflop_learning import surfaces  # noqa: E402

__all__ = [
    "INSTANTS",
    "marker_labels",
    "marker_times",
    "physics_backbone",
    "plot_primitives",
    "write_video",
]

INSTANTS = (0.0, 0.5, 1.0)  # normalised times of the slices and shapes (paper: 3 instants)
INSTANT_COLOURS = ("tab:blue", "tab:orange", "tab:green")
DPI = 110
ROW_HEIGHT_IN, WIDTH_IN = 4.0, 15.0
# a straight arm still gets a y range to be drawn in (the elongation moves along z only)
SHAPE_MIN_HALF_WIDTH_MM = 30.0
MIN_THETA_RANGE = 0.02  # rad: the smallest theta_x axis drawn
MIN_DL_RANGE = 0.1  # of Delta L0: the smallest Delta L axis drawn
LABEL_PAD_STEP_PT = 3.0  # a 3-D axis label that touches its tick labels moves out by this
MAX_LABEL_PAD_PT = 40.0  # and no further (a label that far out has other trouble)
LABEL_CLEARANCE_PT = 3.0  # the least room between a 3-D axis label and its tick labels


def physics_backbone(model, layout, qpos: np.ndarray) -> np.ndarray:
    """Arm points (n, 3) m in the robot base frame at state ``qpos``: the base, every
    segment body (where its joints sit) and the tip."""
    import mujoco

    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    bodies = model.dof_bodyid[np.asarray(layout.slide_dof).ravel()]
    base_pos = data.site_xpos[layout.base_site]
    base_rot = data.site_xmat[layout.base_site].reshape(3, 3)
    points = np.concatenate(
        [[base_pos], data.xpos[np.sort(bodies)], [data.site_xpos[layout.tip_site]]]
    )
    return (points - base_pos) @ base_rot


def _ellipsoid(ax, mean, cov, colour, scale=(1.0, 1.0, 1.0)) -> None:
    values, vectors = np.linalg.eigh(cov)
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    sphere = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], -1)
    points = mean + (sphere * np.sqrt(np.maximum(values, 0))) @ vectors.T
    points = points * np.asarray(scale)
    ax.plot_surface(*np.moveaxis(points, -1, 0), color=colour, alpha=0.25, linewidth=0)


def _components(model):
    """(primitive, weight) pairs whose Gaussians a row draws."""
    if isinstance(model, prim.Combination):
        return list(zip(model.primitives, model.weights, strict=True))
    return [(model, 1.0)]


def _surface_panel(ax, model, x, t, channel: int, label: str, scale: float) -> None:
    s = model.arm.s
    grid_t, grid_s = np.meshgrid(t, s, indexing="ij")
    ax.plot_surface(grid_t, grid_s, scale * x[..., channel], cmap="viridis", alpha=0.55)
    rest = model.arm.rest
    for primitive, weight in _components(model):
        if weight == 0:
            continue
        pair = 0 if channel == prim.THETA_X else 1
        for parts in primitive.ellipsoids():
            mean, cov = parts[pair]
            mean = mean.copy()
            mean[2] = rest[channel] + weight * (mean[2] - rest[channel])  # scaled about rest
            cov = cov * np.outer([1, 1, weight], [1, 1, weight])
            _ellipsoid(ax, mean, cov, "tab:red", scale=(1.0, 1.0, scale))
    for instant, colour in zip(INSTANTS, INSTANT_COLOURS, strict=True):
        row = int(np.argmin(np.abs(t - instant)))
        ax.plot(np.full_like(s, t[row]), s, scale * x[row, :, channel], color="k", linewidth=2)
        ax.plot([t[row]], [s[0]], [scale * x[row, 0, channel]], "o", color=colour)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    # a channel the primitive leaves at rest is drawn flat, not magnified to its rounding
    low, high = scale * float(x[..., channel].min()), scale * float(x[..., channel].max())
    floor = scale * (MIN_THETA_RANGE if channel == prim.THETA_X else MIN_DL_RANGE * rest[channel])
    middle = 0.5 * (low + high)
    if high - low < floor:
        ax.set_zlim(middle - 0.5 * floor, middle + 0.5 * floor)
    ax.set_xlabel("t")
    ax.set_ylabel("s")
    ax.set_zlabel(label)
    ax.view_init(elev=28, azim=-60)


def _shape_panel(ax, model, played, t, backbones) -> None:
    from stiffflop_sim.kinematics import cc as kinematics

    x, cc, record = played["x"], played["cc"], played["record"]
    arm_points = surfaces.from_surfaces(x[..., :3], np.maximum(x[..., prim.DELTA_L], 0.0))
    for n, (instant, colour) in enumerate(zip(INSTANTS, INSTANT_COLOURS, strict=True)):
        row = int(np.argmin(np.abs(t - instant)))
        cc_pts = kinematics.backbone(cc[row], 20)
        label = f"t = {instant:g}"
        ax.plot(1e3 * arm_points[row, :, 1], 1e3 * arm_points[row, :, 2], color="0.6", lw=5)
        ax.plot(1e3 * cc_pts[:, 1], 1e3 * cc_pts[:, 2], "--", color=colour, lw=1.5)
        phys = backbones[n]
        ax.plot(1e3 * phys[:, 1], 1e3 * phys[:, 2], "-", color=colour, lw=2, label=label)
    ax.plot(1e3 * record.tip[:, 1], 1e3 * record.tip[:, 2], ":", color="k", lw=1)
    ax.plot([], [], color="0.6", lw=5, label="DS-GMR arm")
    ax.plot([], [], "--", color="k", lw=1.5, label="CC target")
    ax.plot([], [], "-", color="k", lw=2, label="physics")
    ax.plot([], [], ":", color="k", lw=1, label="physics tip path")
    shown = np.concatenate([arm_points.reshape(-1, 3), record.tip, *backbones])
    low, high = 1e3 * shown.min(axis=0), 1e3 * shown.max(axis=0)
    ax.set_xlim(
        min(low[1], -SHAPE_MIN_HALF_WIDTH_MM) - 5, max(high[1], SHAPE_MIN_HALF_WIDTH_MM) + 5
    )
    ax.set_ylim(high[2] + 5, min(low[2], 0.0) - 5)  # +z points down in the world
    ax.set_aspect("equal")
    ax.set_xlabel("y (mm), base frame")
    ax.set_ylabel("z (mm), points down")
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)


def _drawn_tick_labels(axis) -> list:
    """The tick labels ``axis`` draws: those of its major ticks inside its view interval."""
    low, high = sorted(axis.get_view_interval())
    slack = 1e-9 * (high - low)
    return [
        tick.label1
        for tick in axis.get_major_ticks()
        if low - slack <= tick.get_loc() <= high + slack
        and tick.label1.get_visible()
        and tick.label1.get_text()
    ]


def _clear_axis_labels(fig) -> None:
    """Move out (``labelpad``) every axis label of the 3-D panels of ``fig`` that comes within
    ``LABEL_CLEARANCE_PT`` of a tick label of its axis, ``LABEL_PAD_STEP_PT`` at a time, up to
    ``MAX_LABEL_PAD_PT``."""
    fig.canvas.draw()  # places every panel's ticks and labels
    renderer = fig.canvas.get_renderer()
    clearance = LABEL_CLEARANCE_PT * fig.dpi / 72.0  # px
    for ax in fig.axes:
        if ax.name != "3d":
            continue
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            while axis.labelpad < MAX_LABEL_PAD_PT:
                label = axis.label.get_window_extent(renderer).padded(clearance)
                ticks = [tick.get_window_extent(renderer) for tick in _drawn_tick_labels(axis)]
                if not any(label.overlaps(tick) for tick in ticks):
                    break
                axis.labelpad += LABEL_PAD_STEP_PT
                axis.draw(renderer)  # places this axis's label again (the panel is unchanged)


def plot_primitives(path, models: dict, played: dict, t: np.ndarray, mj_model):
    """Write the figure (module docstring) to ``path`` atomically; ``mj_model`` is the
    MuJoCo model the runs were played on.  Returns the (closed) figure."""
    from stiffflop_sim.atomic import atomic_write
    from stiffflop_sim.physics.layout import ArmLayout

    layout = ArmLayout(mj_model)
    rows = len(played)
    fig = plt.figure(figsize=(WIDTH_IN, ROW_HEIGHT_IN * rows), dpi=DPI)  # laid out as saved
    for r, (name, entry) in enumerate(played.items()):
        model, record = models[name], entry["record"]
        times = model.arm.duration * np.asarray(INSTANTS)
        indices = np.clip(np.searchsorted(record.time, times), 0, record.time.size - 1)
        backbones = [physics_backbone(mj_model, layout, record.qpos[i]) for i in indices]
        ax1 = fig.add_subplot(rows, 3, 3 * r + 1, projection="3d")
        _surface_panel(ax1, model, entry["x"], t, prim.THETA_X, "theta_x (rad)", 1.0)
        ax1.set_title(f"{name}: theta_x surface, Gaussians")
        ax2 = fig.add_subplot(rows, 3, 3 * r + 2, projection="3d")
        _surface_panel(ax2, model, entry["x"], t, prim.DELTA_L, "Delta L (mm)", 1e3)
        ax2.set_title(f"{name}: Delta L surface, Gaussians")
        ax3 = fig.add_subplot(rows, 3, 3 * r + 3)
        _shape_panel(ax3, model, entry, t, backbones)
        tip = entry["report"]["cc_vs_physics"]["tip_error_mm"]
        ax3.set_title(f"{name}: robot at t = 0, 0.5, 1\nCC vs physics tip {tip['rms']:.2f} mm RMS")
    fig.tight_layout()
    _clear_axis_labels(fig)
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=DPI, format="png"))
    plt.close(fig)
    return fig


def marker_times(entry: dict) -> np.ndarray:
    """The ``INSTANTS`` of one played primitive in s from the start of its movement (as its
    record's time): the fractions of its duration, the last of its report's ``t_s``."""
    return np.asarray(INSTANTS) * float(entry["report"]["tip_path_mm"]["t_s"][-1])


def marker_labels(name: str, times_s) -> list[str]:
    """The video's labels of a primitive's markers at ``times_s``: "bend t = 1.00 s", in the
    unit and format of the video's clock ("t = 1.00 s")."""
    return [f"{name} t = {time:.2f} s" for time in times_s]


def write_video(path, mj_model, played: dict, settings) -> dict:
    """The physics runs of ``played`` back to back in one video (module docstring);
    ``settings``: the video's ``VideoOptions``."""
    from stiffflop_sim.video import RenderOptions, RunStates, render

    segments = []
    for name, entry in played.items():
        record = entry["record"]
        times = marker_times(entry)
        markers = np.stack(
            [np.interp(times, record.time, record.tip_target[:, i]) for i in range(3)], -1
        )
        states = RunStates(
            qpos=record.qpos,
            times=record.time,
            tip=record.tip,
            tip_target=record.tip_target,
            stiffness=record.stiffness,
        )
        options = RenderOptions(
            video=settings, markers=markers, marker_labels=marker_labels(name, times)
        )
        segments.append(render.render_frames(mj_model, states, options))
    count = render.write_video(
        itertools.chain(*segments),
        path,
        fps=settings.fps,
        width=settings.width,
        height=settings.height,
    )
    return {"frames": count, "path": str(path)}

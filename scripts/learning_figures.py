"""Figures of the octopus-imitation learning stack, in the spirit of Malekzadeh et al. 2014.

Writes PNGs into ``--out`` (default ``results/figures/``):

- ``fig08_octopus_surfaces.png``: surfaces theta_z, theta_y, theta_x, Delta L over (t, s)
  of the pre-processed reach, black lines at t = 0, 0.5, 1, and the arm at those times
  in 3-D with the tip path (paper Figures 2 and 8);
- ``fig09_retargeting.png``: the same surfaces of the octopus (light grey) and of the
  retargeted two-module robot (green: module 1, red: module 2) (paper Figure 9);
- ``fig09b_module_variables.png``: the robot variables L, alpha, beta over t with the
  hard limits, and octopus vs robot poses at t = 0.2, 0.5, 1 (cf. paper Figure 11a);
- ``fig10_attractor_gmm.png``: observed surfaces x (light blue), attractor surfaces y
  (grey) and the ellipsoids of a 3-component GMM (red) (paper Figure 10); skipped with a
  note when ``stiffflop_learning.dsgmr`` is not importable.

Usage: ``python scripts/learning_figures.py [--out DIR] [--recording FILE]
[--noise-std M --seed N]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from stiffflop_learning import octopus, retarget  # noqa: E402
from stiffflop_learning import surfaces as surfaces_module
from stiffflop_learning.experiment.config import ExperimentConfig  # noqa: E402
from stiffflop_learning.experiment.task import robot_limits  # noqa: E402
from stiffflop_sim.kinematics import cc as kinematics  # noqa: E402

ROBOT = robot_limits()  # the robot's limits, from stiffflop_sim.params

CHANNELS = (r"$\theta_z$ (rad)", r"$\theta_y$ (rad)", r"$\theta_x$ (rad)", r"$\Delta L$ (mm)")
SLICES = (0.0, 0.5, 1.0)  # time indices of the black lines (initial, mid, final)
MODULE_COLOURS = ("tab:green", "tab:red", "tab:blue")


def _surfaces(points: np.ndarray) -> np.ndarray:
    """x = [theta_z, theta_y, theta_x, Delta L in mm] (n_t, n_links, 4) of points in m."""
    angles, offsets = surfaces_module.to_surfaces(points)
    return np.concatenate([angles, 1e3 * offsets[..., None]], axis=-1)


def _grids(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 1.0, x.shape[0])
    s = np.linspace(0.0, 1.0, x.shape[1])  # arm index of each link, base 0 to tip 1
    return t, s


def _label_surface_axes(ax, channel: int) -> None:
    ax.set_xlabel("t (-)", labelpad=-2)
    ax.set_ylabel("s (-)", labelpad=-2)
    ax.set_title(CHANNELS[channel], fontsize=11)
    ax.tick_params(labelsize=7, pad=0)
    ax.view_init(elev=35, azim=-150)  # t runs away from the viewer, s from right to left


def _slice_indices(n_t: int) -> list[int]:
    return [int(round(value * (n_t - 1))) for value in SLICES]


def _set_equal_3d(ax, points: np.ndarray) -> None:
    low, high = points.min(axis=0), points.max(axis=0)
    centre, half = 0.5 * (low + high), 0.5 * np.max(high - low)
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
        setter(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))


def figure_surfaces(points: np.ndarray, path: Path) -> None:
    """Paper Figures 2/8: the four surfaces with three time slices, and the arm in 3-D."""
    x = _surfaces(points)
    t, s = _grids(x)
    grid_t, grid_s = np.meshgrid(t, s, indexing="ij")
    fig = plt.figure(figsize=(13, 7.5))
    for channel in range(4):
        ax = fig.add_subplot(2, 3, (1, 2, 4, 5)[channel], projection="3d")
        ax.plot_surface(grid_t, grid_s, x[..., channel], cmap="viridis", alpha=0.75, linewidth=0)
        for k in _slice_indices(len(t)):
            ax.plot(np.full_like(s, t[k]), s, x[k, :, channel], color="black", linewidth=2)
        _label_surface_axes(ax, channel)
    ax = fig.add_subplot(2, 3, (3, 6), projection="3d")
    mm = 1e3 * points
    for k, grey in zip(_slice_indices(len(t)), ("0.65", "0.35", "0.0"), strict=True):
        ax.plot(*mm[k].T, color=grey, linewidth=3, label=f"t = {t[k]:.1f}")
    ax.scatter(*mm[:, -1].T, color="tab:blue", s=8, label="tip path")
    mid = _slice_indices(len(t))[1]
    frames = surfaces_module.frames_from_surfaces(surfaces_module.to_surfaces(points)[0])[mid]
    scale = 0.06 * np.ptp(mm, axis=(0, 1)).max()
    for j in range(0, frames.shape[0], 12):  # a few link frames of the mid pose (Figure 2)
        for axis, colour in zip(range(3), ("tab:red", "tab:green", "tab:blue"), strict=True):
            ax.quiver(*mm[mid, j], *(scale * frames[j, :, axis]), color=colour, linewidth=0.8)
    ax.scatter(0, 0, 0, color="black", marker="s", s=30, label="base")
    _set_equal_3d(ax, mm.reshape(-1, 3))
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.view_init(elev=12, azim=-15)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("arm poses (frames at t = 0.5: x red, y green, z blue)", fontsize=10)
    fig.suptitle("Pre-processed synthetic octopus reach: Euler-angle and offset surfaces")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def robot_points(cc: np.ndarray, links_per_module: np.ndarray) -> np.ndarray:
    """Backbone (T, sum(links) + 1, 3) of robot chains cc (T, K, 3), links_per_module[k] chords."""
    positions, rotations = kinematics.module_frames(cc)
    pieces = [positions[:, :1]]
    for k, n_links in enumerate(links_per_module):
        gamma = np.arange(1, n_links + 1) / n_links
        local = kinematics.module_point(cc[:, k], gamma)  # F_k(gamma), (T, n_k, 3)
        pieces.append(positions[:, k, None] + np.einsum("tij,tpj->tpi", rotations[:, k], local))
    return np.concatenate(pieces, axis=1)


def figure_retargeting(points: np.ndarray, cc: np.ndarray, path: Path) -> np.ndarray:
    """Paper Figure 9: octopus surfaces (grey) vs the retargeted robot's (per module colour)."""
    x = _surfaces(points)
    bounds = retarget.module_boundaries(x.shape[1], cc.shape[1])
    robot = _surfaces(robot_points(cc, np.diff(bounds)))
    t, s = _grids(x)
    grid_t, grid_s = np.meshgrid(t, s, indexing="ij")
    fig = plt.figure(figsize=(11, 8.5))
    for channel in range(4):
        ax = fig.add_subplot(2, 2, channel + 1, projection="3d")
        ax.plot_wireframe(
            grid_t, grid_s, x[..., channel], color="0.45", linewidth=0.5, rstride=2, cstride=2
        )
        for k in range(cc.shape[1]):
            part = slice(bounds[k], bounds[k + 1] + (k < cc.shape[1] - 1))
            ax.plot_surface(
                grid_t[:, part],
                grid_s[:, part],
                robot[:, part, channel],
                color=MODULE_COLOURS[k],
                alpha=0.55,
                linewidth=0,
            )
        _label_surface_axes(ax, channel)
    handles = [plt.Line2D([], [], color="0.45", label="octopus")] + [
        plt.Rectangle((0, 0), 1, 1, color=MODULE_COLOURS[k], label=f"robot module {k + 1}")
        for k in range(cc.shape[1])
    ]
    fig.legend(handles=handles, loc="lower center", ncol=cc.shape[1] + 1)
    fig.suptitle("Retargeting to a two-module constant-curvature robot (L0 = 50 mm)")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return robot_points(cc, np.diff(bounds))


def figure_module_variables(points, cc, robot, path: Path) -> None:
    """Robot variables over time with the hard limits, and octopus vs robot poses."""
    t = np.linspace(0.0, 1.0, cc.shape[0])
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    panels = (
        (
            axes[0, 0],
            cc[..., 0] / ROBOT.rest_length,
            r"$L / L_0$ (-)",
            (1.0, 1.0 + ROBOT.max_elongation),
        ),
        (axes[0, 1], cc[..., 1], r"$\alpha$ (rad)", None),
        (axes[1, 0], cc[..., 2], r"$\beta$ (rad)", (0.0, ROBOT.max_beta)),
    )
    for ax, values, label, limits in panels:
        for k in range(cc.shape[1]):
            ax.plot(t, values[:, k], color=MODULE_COLOURS[k], linewidth=2, label=f"module {k + 1}")
        if limits is not None:
            for limit in limits:
                ax.axhline(limit, color="black", linestyle="--", linewidth=1)
        ax.set_xlabel("t (-)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0, 0].set_title("module length (dashed: L0 and 1.8 L0)")
    axes[1, 0].set_title(r"bending angle (dashed: 0 and $2\pi/3$)")
    axes[0, 1].set_title("bending-plane direction (unwrapped over t)")
    ax = axes[1, 1]
    for value, shade in zip((0.2, 0.5, 1.0), ("0.7", "0.4", "0.0"), strict=True):
        k = int(round(value * (len(t) - 1)))
        ax.plot(1e3 * points[k, :, 1], 1e3 * points[k, :, 2], color=shade, linewidth=4, alpha=0.6)
        ax.plot(1e3 * robot[k, :, 1], 1e3 * robot[k, :, 2], color="tab:green", linewidth=1.5)
        ax.annotate(
            f"t = {value}",
            1e3 * points[k, -1, 1:],
            fontsize=8,
            xytext=(4, 4),
            textcoords="offset points",
        )
    ax.plot(1e3 * points[:, -1, 1], 1e3 * points[:, -1, 2], ".", color="tab:blue", markersize=3)
    ax.plot(1e3 * robot[:, -1, 1], 1e3 * robot[:, -1, 2], ".", color="tab:red", markersize=3)
    ax.plot([], [], color="0.4", linewidth=4, alpha=0.6, label="octopus")
    ax.plot([], [], color="tab:green", label="robot")
    ax.plot([], [], ".", color="tab:blue", label="octopus tip")
    ax.plot([], [], ".", color="tab:red", label="robot tip")
    ax.set_aspect("equal")
    ax.set_xlabel("y (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title("poses in the y-z plane (the reach plane)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _ellipsoid(mean: np.ndarray, cov: np.ndarray, n_std: float = 1.5, n: int = 20):
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n), np.linspace(0, np.pi, n))
    sphere = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1)
    values, vectors = np.linalg.eigh(cov)
    radii = n_std * np.sqrt(np.maximum(values, 0.0))
    shape = sphere @ (vectors * radii).T + mean
    return shape[..., 0], shape[..., 1], shape[..., 2]


def figure_attractors(points: np.ndarray, path: Path) -> bool:
    """Paper Figure 10: x, attractor y and the GMM ellipsoids; False when dsgmr is missing."""
    try:
        from stiffflop_learning import dsgmr
    except ImportError as error:
        print(f"note: skipping Figure 10, stiffflop_learning.dsgmr is not importable ({error})")
        return False
    x = _surfaces(points)
    t, s = _grids(x)
    model = dsgmr.DSGMR(3, seed=0).fit(t, s, x)
    y = dsgmr.attractor_surfaces(x, t, model.kp, model.kv)
    gmm = model.gmm
    grid_t, grid_s = np.meshgrid(t, s, indexing="ij")
    fig = plt.figure(figsize=(11, 8.5))
    for channel in range(4):
        ax = fig.add_subplot(2, 2, channel + 1, projection="3d")
        ax.plot_surface(
            grid_t, grid_s, x[..., channel], color="lightskyblue", alpha=0.5, linewidth=0
        )
        ax.plot_wireframe(
            grid_t, grid_s, y[..., channel], color="0.45", linewidth=0.4, rstride=3, cstride=3
        )
        dims = [0, 1, 2 + channel]
        for mean, cov in zip(gmm.means, gmm.covariances, strict=True):
            ax.plot_surface(
                *_ellipsoid(mean[dims], cov[np.ix_(dims, dims)]),
                color="red",
                alpha=0.35,
                linewidth=0,
            )
        low = min(x[..., channel].min(), y[..., channel].min())
        high = max(x[..., channel].max(), y[..., channel].max())
        pad = 0.15 * (high - low)
        ax.set_zlim(low - pad, high + pad)
        ax.set_xlim(-0.1, 1.1)
        ax.set_ylim(-0.1, 1.1)
        _label_surface_axes(ax, channel)
    handles = [
        plt.Rectangle((0, 0), 1, 1, color="lightskyblue", label="observed x"),
        plt.Line2D(
            [], [], color="0.45", label=f"attractor y (kP = {model.kp:g}, kV = {model.kv:g})"
        ),
        plt.Rectangle((0, 0), 1, 1, color="red", alpha=0.5, label="GMM, 3 components (1.5 sd)"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=3)
    fig.suptitle("Surface attractors and the GMM over [t, s, y]")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/figures"), help="output folder")
    parser.add_argument(
        "--recording", type=Path, help=".npz or .csv recording (default: synthetic)"
    )
    parser.add_argument("--noise-std", type=float, default=0.0, help="synthetic tracking noise (m)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the synthetic noise")
    args = parser.parse_args(argv)
    try:
        if args.recording is not None:
            raw = octopus.load_recording(args.recording)
        else:
            raw = octopus.generate_reach(noise_std=args.noise_std, seed=args.seed)
        points = octopus.preprocess(raw, robot_length=ExperimentConfig().robot_length)
        angles, offsets = surfaces_module.to_surfaces(points)
        cc, n_clipped = retarget.to_modules_with_report(
            angles, offsets, ROBOT.n_modules, **ROBOT.clip_options()
        )
        args.out.mkdir(parents=True, exist_ok=True)
    except (ValueError, OSError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    written = [args.out / "fig08_octopus_surfaces.png"]
    figure_surfaces(points, written[-1])
    written.append(args.out / "fig09_retargeting.png")
    robot = figure_retargeting(points, cc, written[-1])
    written.append(args.out / "fig09b_module_variables.png")
    figure_module_variables(points, cc, robot, written[-1])
    if figure_attractors(points, args.out / "fig10_attractor_gmm.png"):
        written.append(args.out / "fig10_attractor_gmm.png")
    print(f"retargeted {ROBOT.n_modules} modules: {n_clipped} entries clipped to the hard limits")
    for path in written:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

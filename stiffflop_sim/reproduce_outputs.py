"""Outputs of ``stiffflop reproduce``: report.json, figures, policy.npz and reach.mp4.

- ``build_report``: per method, per run and per iteration k (after 20 + k rollouts) the
  best-so-far reward, its three tip distances (mm) and the new sample's reward; the final and
  imitation figures; the iteration at which 90 % of the final reward is first reached.
- ``plot_convergence`` (paper Fig. 13): mean +- std across runs of the best-so-far reward.
- ``plot_tips`` (paper Fig. 11): octopus tip path, robot tip before and after refinement, the
  three goal points, in the y-z (reach) plane and the x-z plane, mm.
- ``plot_sample_efficiency``: best-so-far reward vs rollouts, RWR vs CMA-ES.
- ``write_video``: MuJoCo replay of the refined policy with the octopus tip targets as markers
  (``stiffflop_sim.render.render_run`` on the replay saved in ``reach_run/``; a minimal EGL
  renderer here if that module is missing).

All matplotlib figures use the Agg backend.
"""

from __future__ import annotations

import json
import math
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from learning import pipeline  # noqa: E402

from . import evaluate  # noqa: E402
from .atomic import atomic_write_npz, atomic_write_text  # noqa: E402

CONVERGENCE_FRACTION = 0.9  # "90 % of the final reward"
METHOD_LABELS = {"rwr": "RWR (paper, eq. 5)", "cma": "CMA-ES"}
METHOD_COLOURS = {"rwr": "tab:blue", "cma": "tab:orange"}
VIDEO_FPS, VIDEO_SIZE, VIDEO_CAMERA = 30, (640, 480), "perspective"


def _finite_list(values, scale: float = 1.0) -> list:
    """JSON-safe list: NaN/inf -> None."""
    return [float(v) * scale if math.isfinite(v) else None for v in np.ravel(values)]


def _rollout_summary(rollout: evaluate.Rollout) -> dict:
    mm = 1e3 * rollout.distances
    return {
        "ok": bool(rollout.ok),
        "reward": float(rollout.reward),
        "distances_mm": _finite_list(mm),
        "mean_distance_mm": float(np.mean(mm)) if rollout.ok else None,
        "n_clipped_targets": int(rollout.n_clipped),
        "message": rollout.message,
    }


def convergence_iteration(best_so_far: np.ndarray) -> int:
    """First iteration k with best_so_far[k] >= 0.9 * best_so_far[-1]."""
    return int(np.argmax(best_so_far >= CONVERGENCE_FRACTION * best_so_far[-1]))


def _run_report(index: int, book, n_initial: int) -> dict:
    best_so_far = np.maximum.accumulate(book.rewards)
    argbest = np.array([int(np.argmax(book.rewards[: n + 1])) for n in range(book.n)])
    iterations = []
    for k in range(book.n - n_initial + 1):
        n = n_initial + k  # rollouts so far
        best = argbest[n - 1]
        iterations.append(
            {
                "iteration": k,
                "rollouts": n,
                "reward": float(best_so_far[n - 1]),
                "distances_mm": _finite_list(book.distances[best], 1e3),
                "sample_reward": None if k == 0 else float(book.rewards[n - 1]),
            }
        )
    curve = np.array([it["reward"] for it in iterations])
    final = argbest[-1]
    final_mm = 1e3 * book.distances[final]
    return {
        "run": index,
        "iterations": iterations,
        "final": {
            "reward": float(book.rewards[final]),
            "distances_mm": _finite_list(final_mm),
            "mean_distance_mm": float(np.mean(final_mm)),
            "rollout": int(final),
        },
        "convergence_iteration": convergence_iteration(curve),
        "n_failed_rollouts": int(np.count_nonzero(~book.ok)),
        "failures": [{"rollout": int(i), "message": m} for i, m in book.failures],
        "reward_per_rollout": _finite_list(book.rewards),
    }


def _method_summary(run_reports: list[dict], imitation_reward: float) -> dict:
    finals = np.array([r["final"]["reward"] for r in run_reports])
    mean_mm = np.array([r["final"]["mean_distance_mm"] for r in run_reports])
    conv = np.array([r["convergence_iteration"] for r in run_reports])
    curves = np.array([[it["reward"] for it in r["iterations"]] for r in run_reports])
    return {
        "reward_rose_in_every_run": bool(np.all(finals > imitation_reward)),
        "final_reward_mean": float(finals.mean()),
        "final_reward_std": float(finals.std()),
        "final_mean_distance_mm_mean": float(mean_mm.mean()),
        "final_mean_distance_mm_worst": float(mean_mm.max()),
        "convergence_iterations": conv.tolist(),
        "fraction_converged_within_20": float(np.mean(conv <= 20)),
        # the paper's reading of its Fig. 13: the mean best-so-far curve across runs
        "mean_curve_convergence_iteration": convergence_iteration(curves.mean(axis=0)),
        "n_failed_rollouts": int(sum(r["n_failed_rollouts"] for r in run_reports)),
    }


def build_report(
    *,
    options,
    iterations,
    workers,
    demo,
    imitation,
    retargeted,
    results,
    n_initial,
    wall_time_s,
    n_rollouts,
    best,
) -> dict:
    imitation_summary = _rollout_summary(imitation)
    methods = {}
    for name, runs in results.items():
        run_reports = [_run_report(i, run.book, n_initial) for i, run in enumerate(runs)]
        methods[name] = {
            "summary": _method_summary(run_reports, imitation.reward),
            "runs": run_reports,
        }
    return {
        "method": options["method"],
        "evaluator": options["evaluator"],
        "seed": options["seed"],
        "options": {**options, "iterations": iterations, "workers": workers},
        "demonstration": {
            "reproduction_error": pipeline.reproduction_error(),
            "goal_m": demo.goal.tolist(),
            "goal_times": list(pipeline.GOAL_TIMES),
            "arm_length_m": demo.arm_length,
        },
        "imitation": imitation_summary,
        "retargeted_without_dsgmr": _rollout_summary(retargeted),
        "methods": methods,
        "best": best,
        "wall_time_s": float(wall_time_s),
        "rollouts": int(n_rollouts),
        "rollouts_per_second": float(n_rollouts / wall_time_s) if wall_time_s > 0 else None,
    }


def write_report(path: pathlib.Path, report: dict) -> None:
    atomic_write_text(path, json.dumps(report, indent=2, allow_nan=False) + "\n")


def summary_text(report: dict) -> str:
    lines = [
        f"imitation: reward {report['imitation']['reward']:.3f}, tip distances "
        f"{_fmt_mm(report['imitation']['distances_mm'])} mm"
    ]
    for name, result in report["methods"].items():
        s = result["summary"]
        lines.append(
            f"{name}: final reward {s['final_reward_mean']:.3f} +- {s['final_reward_std']:.3f}, "
            f"mean tip distance {s['final_mean_distance_mm_mean']:.2f} mm, 90 % of final by "
            f"iteration {s['convergence_iterations']} (mean curve: "
            f"{s['mean_curve_convergence_iteration']})"
        )
    lines.append(
        f"{report['rollouts']} rollouts in {report['wall_time_s']:.1f} s "
        f"({report['rollouts_per_second']:.2f} /s)"
    )
    return "\n".join(lines)


def _fmt_mm(values) -> str:
    return ", ".join("nan" if v is None else f"{v:.2f}" for v in values)


def write_policy(path, demo, policy, cc, refined: evaluate.Rollout) -> None:
    """policy.npz: t (T,) s and cc (T, K, 3) (``simulate.load_trajectory``), plus the policy
    (36,), the octopus goal (9,) m and the goal the refined policy achieved (9,) m."""
    atomic_write_npz(
        pathlib.Path(path),
        t=evaluate.T_MOTION * demo.t,
        cc=cc,
        policy=policy,
        goal=demo.goal,
        achieved_goal=refined.goal,
    )


def _best_curves(report: dict, name: str) -> np.ndarray:
    runs = report["methods"][name]["runs"]
    return np.array([[it["reward"] for it in run["iterations"]] for run in runs])


def plot_convergence(path, report: dict) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name in report["methods"]:
        curves = _best_curves(report, name)
        k = np.arange(curves.shape[1])
        mean, std = curves.mean(axis=0), curves.std(axis=0)
        colour = METHOD_COLOURS[name]
        ax.plot(k, mean, color=colour, linewidth=2, label=f"{METHOD_LABELS[name]}, mean")
        ax.fill_between(k, mean - std, mean + std, color=colour, alpha=0.25, label="+- 1 std")
    ax.axhline(report["imitation"]["reward"], color="0.3", linestyle="--", label="imitation only")
    n_runs = report["options"]["runs"]
    ax.set_xlabel("iteration (one rollout each, after 20 initial rollouts)")
    ax.set_ylabel("best reward so far (-)")
    ax.set_ylim(0.0, 1.0)
    ax.set_title(f"Self-refinement convergence, {n_runs} run(s), {report['evaluator']} rollouts")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_sample_efficiency(path, report: dict) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, result in report["methods"].items():
        per_rollout = np.array([r["reward_per_rollout"] for r in result["runs"]], dtype=float)
        curves = np.maximum.accumulate(np.nan_to_num(per_rollout), axis=1)
        n = np.arange(1, curves.shape[1] + 1)
        mean, std = curves.mean(axis=0), curves.std(axis=0)
        colour = METHOD_COLOURS[name]
        ax.plot(n, mean, color=colour, linewidth=2, label=METHOD_LABELS[name])
        ax.fill_between(n, mean - std, mean + std, color=colour, alpha=0.2)
    ax.axhline(report["imitation"]["reward"], color="0.3", linestyle="--", label="imitation only")
    ax.set_xlabel("rollouts (-)")
    ax.set_ylabel("best reward so far (-)")
    ax.set_ylim(0.0, 1.0)
    ax.set_title(
        f"Sample efficiency at equal budget ({report['options']['runs']} runs, mean +- std)"
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_tips(path, demo, imitation, refined, evaluator_name: str) -> None:
    octopus_tip = 1e3 * demo.tip_path
    goals = 1e3 * demo.goal.reshape(3, 3)
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.5))
    for ax, (i, j), plane in zip(axes, ((1, 2), (0, 2)), ("y-z (reach)", "x-z"), strict=True):
        for k in pipeline.GOAL_TIMES:  # octopus arm at the goal times, light grey
            n = int(round(k * (demo.t.size - 1)))
            ax.plot(
                1e3 * demo.points[n, :, i], 1e3 * demo.points[n, :, j], color="0.8", linewidth=3
            )
        ax.plot(octopus_tip[:, i], octopus_tip[:, j], color="0.2", linewidth=2, label="octopus tip")
        for rollout, colour, label in (
            (imitation, "tab:red", "robot tip, imitation only"),
            (refined, "black", "robot tip, after refinement"),
        ):
            if rollout.ok:
                tip = 1e3 * rollout.tip_path
                ax.plot(tip[:, i], tip[:, j], ".", color=colour, markersize=4, label=label)
        ax.scatter(
            goals[:, i],
            goals[:, j],
            s=90,
            facecolor="none",
            edgecolor="tab:green",
            linewidth=2,
            label="goals t = 0.2, 0.5, 1",
            zorder=5,
        )
        for value, goal in zip(pipeline.GOAL_TIMES, goals, strict=True):
            ax.annotate(
                f"t = {value}",
                (goal[i], goal[j]),
                xytext=(6, -10),
                textcoords="offset points",
                fontsize=8,
            )
        ax.plot(0, 0, "ks", markersize=6)
        ax.set_xlabel(f"{'xyz'[i]} (mm)")
        ax.set_ylabel(f"{'xyz'[j]} (mm)")
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_title(f"{plane} plane, base frame")
    axes[0].legend(fontsize=8, loc="best")
    dist = ", ".join(f"{1e3 * d:.1f}" for d in refined.distances)
    fig.suptitle(
        f"Octopus vs STIFF-FLOP tip ({evaluator_name} rollouts): imitation reward "
        f"{imitation.reward:.3f}, refined {refined.reward:.3f} (distances {dist} mm)"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---- video ----------------------------------------------------------------------------
def write_video(path, demo, cc, *, progress: bool = False) -> pathlib.Path:
    """reach.mp4: physics replay of cc with the octopus goal tips as markers (base frame)."""
    physics = evaluate.PhysicsEvaluator(demo.goal)
    record = physics.run(cc, demo.t)
    markers = demo.goal.reshape(3, 3)
    path = pathlib.Path(path)
    try:
        from . import render  # written by another helper; used when it is there
    except ImportError:
        render = None
    if render is not None and hasattr(render, "render_run"):
        run_dir = path.with_name("reach_run")  # kept: ``stiffflop render`` can re-render it
        record.save(run_dir)
        render.render_run(
            run_dir,
            path,
            fps=VIDEO_FPS,
            width=VIDEO_SIZE[0],
            height=VIDEO_SIZE[1],
            camera=VIDEO_CAMERA,
            markers=markers,
            progress=progress,
        )
        return path
    _render_minimal(physics._model, record, path, markers, progress)
    return path


def _render_minimal(model, record, path: pathlib.Path, markers: np.ndarray, progress: bool):
    import imageio_ffmpeg
    import mujoco
    from tqdm import tqdm

    from .robot import ArmLayout

    layout = ArmLayout(model)
    data = mujoco.MjData(model)
    width, height = VIDEO_SIZE
    times = np.arange(0.0, record.time[-1], 1.0 / VIDEO_FPS)
    frames = np.searchsorted(record.time, times).clip(0, record.time.size - 1)
    tmp = path.with_name(f".{path.stem}.tmp.mp4")
    writer = imageio_ffmpeg.write_frames(
        str(tmp),
        (width, height),
        fps=VIDEO_FPS,
        codec="libx264",
        pix_fmt_out="yuv420p",
        macro_block_size=1,
        output_params=["-loglevel", "error"],
    )
    writer.send(None)
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        for index in tqdm(
            frames, desc="reach.mp4", unit="frame", disable=not progress, leave=False
        ):
            data.qpos[:] = record.qpos[index]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=VIDEO_CAMERA)
            origin, rot = layout.base_frame(data)
            for marker in markers:  # octopus tip targets, green spheres
                scene = renderer.scene
                if scene.ngeom >= scene.maxgeom:
                    break
                mujoco.mjv_initGeom(
                    scene.geoms[scene.ngeom],
                    mujoco.mjtGeom.mjGEOM_SPHERE,
                    np.array([0.004, 0.0, 0.0]),
                    origin + rot @ marker,
                    np.eye(3).ravel(),
                    np.array([0.1, 0.8, 0.2, 0.9], dtype=np.float32),
                )
                scene.ngeom += 1
            writer.send(np.ascontiguousarray(renderer.render()).tobytes())
    writer.close()
    tmp.replace(path)

"""``report.json`` and ``policy.npz`` of the experiment, and the console summary.

``build_report``: per method, per run and per iteration k (after n_initial + k rollouts) the
best-so-far reward, its three tip distances (mm) and the new sample's reward; the final and
imitation figures; the iteration at which 90 % of the final reward is first reached; the
demonstration (which one: ``config.demo``, its module count, its reproduction error) and how
far its scaled goals lie outside the robot's pressure-feasible static workspace
(``task.goal_workspace``): a goal outside it cannot be reached by any policy, so the tip
distances of that goal cannot fall below that distance.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib

import numpy as np

from stiffflop_learning import pipeline
from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.rollouts.evaluators import Rollout
from stiffflop_sim.atomic import atomic_write_npz, atomic_write_text
from stiffflop_sim.model.resources import SCENE_XML
from stiffflop_sim.run.record import model_names

__all__ = [
    "RunCost",
    "build_report",
    "convergence_iteration",
    "numbers",
    "summary_text",
    "write_policy",
    "write_report",
]

CONVERGENCE_FRACTION = 0.9  # "90 % of the final reward"
# the paper's claim (Fig. 13): RWR reaches its final reward within 20 iterations; the same
# number as the report's ``fraction_converged_within_20``
PAPER_CONVERGENCE_ITERATIONS = 20
# what differs between two runs of the same experiment: wall times, and how it was run
TIMING_KEYS = (
    "wall_time_s",
    "total_wall_time_s",
    "rollouts_per_second",
    "simulated_rollouts",  # the imitation is simulated again by each invocation
    "timing",
    "workers",
    "worker_restarts",
)


def numbers(report: dict) -> dict:
    """The report without ``TIMING_KEYS``: equal for equal seeds and settings."""
    return {k: v for k, v in report.items() if k not in TIMING_KEYS}


def _finite_list(values, scale: float = 1.0) -> list:
    """JSON-safe list: NaN/inf -> None."""
    return [float(v) * scale if math.isfinite(v) else None for v in np.ravel(values)]


def _rollout_summary(rollout: Rollout) -> dict:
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
    """One run's figures from its ``History``."""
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


@dataclasses.dataclass(frozen=True, kw_only=True)
class RunCost:
    """What an experiment cost, for its report (``TIMING_KEYS``: not its numbers).

    Fields (keyword-only)
    ---------------------
    workers : processes (or Ray CPUs) of this invocation.
    wall_time_s : s, the search's wall time over every invocation on the folder.
    simulated_rollouts : rollouts simulated over every invocation on the folder (fewer than
        those on record: the imitation's rollout 0 is simulated once for all runs).
    """

    workers: int
    wall_time_s: float
    simulated_rollouts: int


def build_report(
    *,
    config: ExperimentConfig,
    demo: pipeline.Demonstration,
    imitation: Rollout,
    retargeted: Rollout,
    results: dict,
    best: dict,
    cost: RunCost,
) -> dict:
    """The report of a finished experiment; ``results`` maps a method to its runs' histories,
    ``best`` names the best rollout (method, run, rollout), ``cost`` is what it took.

    ``rollouts`` counts the rollouts on record, ``budget`` per run and method (what the progress
    bar, ``timing`` and ``reward_per_rollout`` count); ``simulated_rollouts``
    (``cost.simulated_rollouts``) those simulated over every invocation on the folder, and
    ``rollouts_per_second`` is theirs."""
    wall_time_s, n_simulated = cost.wall_time_s, cost.simulated_rollouts
    methods = {}
    for name, histories in results.items():
        run_reports = [_run_report(i, h, config.n_initial) for i, h in enumerate(histories)]
        methods[name] = {
            "summary": _method_summary(run_reports, imitation.reward),
            "runs": run_reports,
        }
    return {
        "method": config.method,
        "evaluator": config.evaluator,
        "seed": config.seed,
        "config": config.to_json(),
        "workers": int(cost.workers),
        "demonstration": {
            "demo": config.demo,
            "demo_sha256": config.demo_sha256,
            "n_modules": config.n_modules,
            "robot_length_m": config.robot_length,
            "reproduction_error": task.reproduction_error(config),
            "goal_workspace": task.goal_workspace(config),
            "goal_m": demo.goal.tolist(),
            "goal_times": list(pipeline.GOAL_TIMES),
            "arm_length_m": demo.arm_length,
        },
        "imitation": _rollout_summary(imitation),
        "retargeted_without_dsgmr": _rollout_summary(retargeted),
        "methods": methods,
        "best": best,
        "wall_time_s": float(wall_time_s),
        "rollouts": int(sum(len(h) * config.budget for h in results.values())),
        "simulated_rollouts": int(n_simulated),
        "rollouts_per_second": float(n_simulated / wall_time_s) if wall_time_s > 0 else None,
    }


def write_report(path: pathlib.Path, report: dict) -> None:
    atomic_write_text(path, json.dumps(report, indent=2, allow_nan=False) + "\n")


def summary_text(report: dict) -> str:
    """The console summary of a report: one line for the imitation, one per method, one for
    the rollouts; plain numbers, no Python lists, and no spread for a single run."""
    imitation = report["imitation"]
    lines = [
        f"imitation: reward {imitation['reward']:.3f}, tip distances "
        f"{_fmt_mm(imitation['distances_mm'])} mm"
    ]
    reach = report["demonstration"].get("goal_workspace")
    if reach is not None and any(reach["outside"]):
        lines.insert(0, _outside_line(reach))
    n_runs = report["config"]["runs"]
    for name, result in report["methods"].items():
        lines.append(f"{name}: " + _method_line(result["summary"], n_runs))
    lines.append(_rollouts_line(report))
    return "\n".join(lines)


def _outside_line(reach: dict) -> str:
    """Which goals lie outside the feasible workspace, and by how much."""
    parts = [
        f"t = {t:g}: {_mm(d)} mm"
        for t, d, out in zip(
            pipeline.GOAL_TIMES, reach["distance_mm"], reach["outside"], strict=True
        )
        if out
    ]
    return (
        "warning: goals outside the robot's pressure-feasible workspace (no policy reaches "
        f"closer): {', '.join(parts)}"
    )


def _method_line(summary: dict, n_runs: int) -> str:
    """One method's figures; with several runs, their spread and how many converged."""
    conv = np.asarray(summary["convergence_iterations"])
    failed = summary["n_failed_rollouts"]
    failures = f", {failed} failed rollout{'s' if failed != 1 else ''}" if failed else ""
    if n_runs == 1:
        return (
            f"final reward {summary['final_reward_mean']:.3f}, mean tip distance "
            f"{_mm(summary['final_mean_distance_mm_mean'])} mm, 90 % of the final reward by "
            f"iteration {int(conv[0])}{failures}"
        )
    within = int(np.count_nonzero(conv <= PAPER_CONVERGENCE_ITERATIONS))
    return (
        f"final reward {summary['final_reward_mean']:.3f} +- {summary['final_reward_std']:.3f} "
        f"({n_runs} runs), mean tip distance {_mm(summary['final_mean_distance_mm_mean'])} mm "
        f"(worst run {_mm(summary['final_mean_distance_mm_worst'])} mm), 90 % of the final "
        f"reward by iteration: median {np.median(conv):g}, {within} of {n_runs} runs within "
        f"{PAPER_CONVERGENCE_ITERATIONS} (mean curve: "
        f"{summary['mean_curve_convergence_iteration']}){failures}"
    )


def _rollouts_line(report: dict) -> str:
    """The rollouts on record and how many were simulated, in how long (over every invocation
    on the folder)."""
    rate, n, simulated = (
        report["rollouts_per_second"],
        report["rollouts"],
        report.get("simulated_rollouts", report["rollouts"]),
    )
    per_second = "" if rate is None or simulated == 0 else f" ({rate:.1f} /s)"
    seconds = f"in {report['wall_time_s']:.1f} s{per_second}"
    if simulated == n:
        return f"{n} rollouts {seconds}"
    runs = report["config"]["runs"]
    per_run = f" ({n // runs} per run)" if runs > 1 else ""
    return f"{n} rollouts on record{per_run}, {simulated} simulated {seconds}"


def _mm(value: float) -> str:
    """A distance in mm: hundredths below 1 mm (the refined tips' scale), else 3 digits."""
    return f"{value:.2f}" if value < 1 else f"{value:.3g}"


def _fmt_mm(values) -> str:
    return ", ".join("nan" if v is None else _mm(v) for v in values)


def write_policy(path, config: ExperimentConfig, demo, policy, cc, refined: Rollout) -> None:
    """policy.npz: t (T,) s and cc (T, K, 3) as ``simulate.load_trajectory`` reads them, with
    their start and timing (``initial``, ``settle`` and ``duration`` s) and the model they were
    refined on (``model_file``, ``model_sha256``, ``robot_file_sha256``): ``stiffflop simulate
    policy.npz`` replays the rollout exactly with no extra flags, for any module count, from
    any folder; then the policy (36,), the octopus goal (9,) m and the goal the refined policy
    achieved (9,) m."""
    atomic_write_npz(
        pathlib.Path(path),
        t=config.motion_duration * demo.t,
        cc=cc,
        settle=np.float64(config.settle),
        initial=np.str_(config.initial),
        feasibility=np.str_(config.feasibility),
        duration=np.float64(config.motion_duration + config.tail),
        policy=policy,
        goal=demo.goal,
        achieved_goal=refined.goal,
        # the arm it was refined on, found from any folder (``record.locate_model``)
        **{k: np.str_(v) for k, v in model_names(config.model_path or SCENE_XML).items() if v},
    )

"""The RWR goal-step trust region (``ExperimentConfig.rwr_max_step``) over 30 physics runs.

Runs the paper's experiment (``stiffflop reproduce``: 30 runs, the default budget, physics
rollouts) once per seed and trust region, each in its own folder under ``--out`` (an
interrupted study resumes: each experiment continues from its checkpoints, a finished one is
only re-read), and writes ``trust_region.json`` and ``trust_region.md`` there: per seed and
``rwr_max_step`` (the cap per direction, ``rwr_direction_step``, at the config's default), the
mean final reward and its std, the mean over runs of the best rollout's mean tip distance with
its median and worst, the runs at or below 1 mm, and the mean best
reward after 11 iterations.  The table in ``docs/experiment.md`` comes from it.  About 4-6 min
per experiment at 2 workers.

Usage: .venv/bin/python scripts/trust_region_study.py --out results/trust_region
       [--seeds 0,1] [--max-steps none,3,4,5] [--workers 2] [--runs 30]
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np

from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.runner import ReproduceOptions, reproduce
from stiffflop_sim.atomic import atomic_write_json, atomic_write_text
from stiffflop_sim.errors import UserInputError

EARLY_ITERATION = 11  # "best after 11 iterations" (31 rollouts): how fast a variant starts


def _max_step(text: str) -> float | None:
    if text.strip().lower() == "none":
        return None
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (np.isfinite(value) and value > 0):
        raise UserInputError(f"--max-steps entry {text!r}; allowed: 'none' or a number > 0")
    return value


def summarise(report: dict) -> dict:
    """The study's figures from one experiment's ``report.json`` (RWR)."""
    rwr = report["methods"]["rwr"]
    finals, tips, early = [], [], []
    for run in rwr["runs"]:
        last = run["iterations"][-1]
        finals.append(last["reward"])
        tips.append(float(np.mean(last["distances_mm"])))
        early.append(run["iterations"][min(EARLY_ITERATION, len(run["iterations"]) - 1)]["reward"])
    tips = np.array(tips)
    return {
        "final_reward_mean": float(np.mean(finals)),
        "final_reward_std": float(np.std(finals)),
        "tip_mm_mean": float(tips.mean()),
        "tip_mm_median": float(np.median(tips)),
        "tip_mm_worst": float(tips.max()),
        "runs_at_or_below_1mm": int(np.sum(tips <= 1.0)),
        "best_reward_after_11_iterations": float(np.mean(early)),
        "reward_rose_in_every_run": bool(rwr["summary"]["reward_rose_in_every_run"]),
    }


def table(rows: list[dict]) -> str:
    lines = [
        "| seed | rwr_max_step | final reward | tip mean (median, worst) mm | runs <= 1 mm "
        "| best after 11 it. |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for row in rows:
        s = row["summary"]
        lines.append(
            f"| {row['seed']} | {row['rwr_max_step']} | {s['final_reward_mean']:.4f} +- "
            f"{s['final_reward_std']:.3f} | {s['tip_mm_mean']:.2f} ({s['tip_mm_median']:.2f}, "
            f"{s['tip_mm_worst']:.2f}) | {s['runs_at_or_below_1mm']} | "
            f"{s['best_reward_after_11_iterations']:.3f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, required=True)
    parser.add_argument("--seeds", default="0,1")
    parser.add_argument("--max-steps", default="none,3,4,5")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--runs", type=int, default=30, help="runs per experiment (30: the paper)")
    args = parser.parse_args(argv)
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
    except ValueError as error:
        raise UserInputError(
            f"--seeds {args.seeds!r}; allowed: integers >= 0, comma-separated"
        ) from error
    steps = [_max_step(s) for s in args.max_steps.split(",")]
    rows = []
    for seed in seeds:
        for step in steps:
            config = ExperimentConfig(runs=args.runs, seed=seed, rwr_max_step=step)
            folder = args.out / f"seed{seed}_max_step_{step}"
            started = (folder / "config.json").is_file()
            options = ReproduceOptions(
                workers=args.workers, resume=started, video=None, progress=False
            )
            report = reproduce(config, folder, options)
            rows.append({"seed": seed, "rwr_max_step": step, "summary": summarise(report)})
            print(table(rows[-1:]).splitlines()[-1], flush=True)
    atomic_write_json(args.out / "trust_region.json", rows)
    atomic_write_text(args.out / "trust_region.md", table(rows))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except UserInputError as error:
        sys.exit(f"trust_region_study: {error}")

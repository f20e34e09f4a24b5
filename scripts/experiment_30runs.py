"""The paper's 30-run experiment on physics rollouts: RWR vs CMA-ES, at 1 and 2 workers.

Runs ``stiffflop_learning.experiment.reproduce`` (method "both", physics rollouts) once per worker
count into ``OUT/workers{W}/`` and writes ``OUT/summary.json`` with, per method:

- whether the reward rose from imitation to final in every run;
- the mean final tip distance over the three time points (mm), mean and worst over runs;
- the iteration at which 90 % of the final reward is first reached, per run, and the fraction
  of runs within 20 iterations;
- RWR vs CMA-ES at equal budget (mean +- std of the best-so-far reward after every 10
  rollouts);
and wall time and rollouts/s per worker count, and whether the numbers are identical across
worker counts (they must be: all random numbers are drawn in the main process).

Usage::

    python scripts/experiment_30runs.py [--out DIR] [--runs 30] [--iterations 80]
        [--workers 1,2] [--seed 0] [--resume]

Figures and timings of the last measurement: ``docs/experiment.md``.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

from stiffflop_learning.experiment import ExperimentConfig, ReproduceOptions, reproduce
from stiffflop_learning.experiment.outputs.report import numbers
from stiffflop_sim.errors import UserInputError


def _equal_budget(report: dict, step: int = 10) -> dict:
    table = {}
    for name, result in report["methods"].items():
        rewards = np.array([run["reward_per_rollout"] for run in result["runs"]], dtype=float)
        best = np.maximum.accumulate(np.nan_to_num(rewards), axis=1)
        marks = list(range(step, best.shape[1] + 1, step))
        table[name] = {
            "rollouts": marks,
            "best_reward_mean": [float(best[:, n - 1].mean()) for n in marks],
            "best_reward_std": [float(best[:, n - 1].std()) for n in marks],
        }
    return table


def summarise(reports: dict[int, dict]) -> dict:
    first = next(iter(reports.values()))
    methods = {}
    for name, result in first["methods"].items():
        s = result["summary"]
        methods[name] = {
            "reward_rose_in_every_run": s["reward_rose_in_every_run"],
            "final_reward_mean": s["final_reward_mean"],
            "final_mean_distance_mm_mean": s["final_mean_distance_mm_mean"],
            "final_mean_distance_mm_worst": s["final_mean_distance_mm_worst"],
            "convergence_iteration_per_run": s["convergence_iterations"],
            "fraction_converged_within_20": s["fraction_converged_within_20"],
            "n_failed_rollouts": s["n_failed_rollouts"],
            "targets_met": {
                "reward_rises_in_every_run": s["reward_rose_in_every_run"],
                "mean_distance_at_most_2mm": s["final_mean_distance_mm_mean"] <= 2.0,
                "90pct_within_20_iterations_in_every_run": s["fraction_converged_within_20"] == 1.0,
            },
        }
    comparable = [numbers(r) for r in reports.values()]
    return {
        "runs": first["config"]["runs"],
        "iterations": first["config"]["iterations"],
        "seed": first["seed"],
        "evaluator": first["evaluator"],
        "imitation": first["imitation"],
        "dsgmr_reproduction_error": first["demonstration"]["reproduction_error"],
        "methods": methods,
        "equal_budget": _equal_budget(first),
        "timing_by_workers": {
            str(w): {
                "wall_time_s": r["wall_time_s"],
                "rollouts": r["rollouts"],
                "rollouts_per_second": r["rollouts_per_second"],
                "per_method": r["timing"],
            }
            for w, r in reports.items()
        },
        "identical_across_workers": all(n == comparable[0] for n in comparable),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=pathlib.Path, default=pathlib.Path("results/experiment_30runs")
    )
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--iterations", type=int, default=ExperimentConfig().iterations)
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--resume", action="store_true")
    args = parser.parse_args(argv)
    try:
        counts = [int(w) for w in args.workers.split(",") if w.strip()]
        reports = {}
        for workers in counts:
            config = ExperimentConfig(
                runs=args.runs, iterations=args.iterations, seed=args.seed, method="both"
            )
            reports[workers] = reproduce(
                config,
                args.out / f"workers{workers}",
                ReproduceOptions(workers=workers, resume=args.resume, video=None),
            )
    except UserInputError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    summary = summarise(reports)
    path = args.out / "summary.json"
    path.write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps(summary["methods"], indent=2))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

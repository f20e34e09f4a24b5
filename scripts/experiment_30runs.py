"""The paper's 30-run experiment on physics rollouts: RWR vs CMA-ES, at 1 and 2 workers.

Runs ``stiffflop_sim.reproduce.reproduce(method="both", evaluator="physics")`` once per worker
count into ``OUT/workers{W}/`` and writes ``OUT/summary.json`` with, per method:

- whether the reward rose from imitation to final in every run;
- the mean final tip distance over the three time points (mm), mean and worst over runs;
- the iteration at which 90 % of the final reward is first reached, per run, and the fraction
  of runs within 20 iterations;
- RWR vs CMA-ES at equal budget (mean +- std of the best-so-far reward after every 10
  rollouts);
and wall time and rollouts/s per worker count, and whether the numbers are identical across
worker counts (they must be: all random numbers are drawn in the main process).

The issue's targets (30 runs): reward rises in every run; mean final distance <= 2 mm; 90 %
of final reward within 20 iterations.  Usage::

    python scripts/experiment_30runs.py [--out DIR] [--runs 30] [--iterations 40]
        [--workers 1,2] [--seed 0]

Measured with --runs 4 on this 2-core machine: 1.49 rollouts/s at 1 worker, 2.93 at 2, numbers
identical.  30 runs x 2 methods x 60 rollouts = 3600 rollouts: ~40 min at 1 worker and ~21 min
at 2, so ~61 min for the default --workers 1,2 (``--workers 2`` alone: ~21 min).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

from stiffflop_sim.reproduce import DEFAULT_ITERATIONS, reproduce

TIMING_KEYS = ("wall_time_s", "total_wall_time_s", "rollouts_per_second", "rollouts", "timing")


def _numbers(report: dict) -> dict:
    clean = {k: v for k, v in report.items() if k not in TIMING_KEYS}
    clean["options"] = {k: v for k, v in report["options"].items() if k != "workers"}
    return clean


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
    numbers = [_numbers(r) for r in reports.values()]
    return {
        "runs": first["options"]["runs"],
        "iterations": first["options"]["iterations"],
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
        "identical_across_workers": all(n == numbers[0] for n in numbers),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=pathlib.Path, default=pathlib.Path("results/experiment_30runs")
    )
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--iterations", type=int, default=DEFAULT_ITERATIONS)
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--resume", action="store_true")
    args = parser.parse_args(argv)
    try:
        counts = [int(w) for w in args.workers.split(",") if w.strip()]
        reports = {}
        for workers in counts:
            reports[workers] = reproduce(
                args.out / f"workers{workers}",
                runs=args.runs,
                iterations=args.iterations,
                seed=args.seed,
                workers=workers,
                method="both",
                evaluator="physics",
                resume=args.resume,
                video=False,
            )
    except ValueError as error:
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

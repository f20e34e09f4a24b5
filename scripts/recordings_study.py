"""The experiment on each synthetic recording of ``stiffflop_learning.recordings`` (issue 22).

Saves every recording of ``recordings.RECORDINGS`` to ``--out``/recordings/<name>.npz (written
once: its hash is in the experiment's config.json), runs ``stiffflop reproduce`` on it in
``--out``/<name>/ (and on the built-in octopus reach in ``--out``/octopus/, the reference),
and writes ``recordings_study.json`` and ``recordings_study.md`` into ``--out``: per
demonstration, the DS-GMR reproduction error, the goals' distance to the feasible workspace,
the imitation's and the retargeted (without DS-GMR) figures, the final mean tip distance over
runs (mean, worst), the final reward and the convergence iterations of RWR.  An interrupted
study resumes: an unfinished experiment continues from its checkpoints, a finished one is only
re-read.  The table in ``docs/recordings_study.md`` comes from it.

Usage: .venv/bin/python scripts/recordings_study.py --out results/recordings
       [--evaluator physics] [--runs 2] [--iterations N] [--workers 1]
(``--iterations``: the experiment's default, ``ExperimentConfig().iterations``.)
       [--recordings planar_bend,helix,...] [--no-octopus]
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np

from stiffflop_learning import octopus, recordings
from stiffflop_learning.experiment.config import EVALUATORS, ExperimentConfig
from stiffflop_learning.experiment.runner import ReproduceOptions, reproduce
from stiffflop_sim.atomic import atomic_write_json, atomic_write_text
from stiffflop_sim.errors import UserInputError

REFERENCE = "octopus"  # the built-in demonstration the experiment is tuned on
POOR_MM = 0.5  # final mean tip distance above which a recording "refines poorly" (issue 22)


def _positive_int(name: str, value: int) -> int:
    if value < 1:
        raise UserInputError(f"--{name} {value}; allowed: an integer >= 1")
    return value


def _names(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in recordings.RECORDINGS]
    if unknown or not names:
        raise UserInputError(
            f"--recordings {text!r}; allowed: comma-separated names of "
            f"{', '.join(recordings.RECORDINGS)}"
        )
    return names


def recording_file(out: pathlib.Path, name: str) -> pathlib.Path:
    """The saved recording ``name``, written on first use only (a rewrite changes its hash)."""
    path = out / "recordings" / f"{name}.npz"
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        octopus.save_recording(path, recordings.RECORDINGS[name][0]())
    return path


def summarise(report: dict) -> dict:
    """The study's figures from one experiment's ``report.json``."""
    demo, rwr = report["demonstration"], report["methods"]["rwr"]["summary"]
    finals = [run["iterations"][-1] for run in report["methods"]["rwr"]["runs"]]
    best_iteration = [
        int(np.argmax([it["reward"] for it in run["iterations"]]))
        for run in report["methods"]["rwr"]["runs"]
    ]
    return {
        "reproduction_rms_percent": demo["reproduction_error"]["rms_percent"],
        "reproduction_max_percent": demo["reproduction_error"]["max_percent"],
        "policy_model_rms_percent": demo["reproduction_error"]["policy_model"]["rms_percent"],
        "goal_workspace_mm": demo["goal_workspace"]["distance_mm"],
        "goal_workspace_max_mm": demo["goal_workspace"]["max_distance_mm"],
        "imitation_reward": report["imitation"]["reward"],
        "imitation_tip_mm": report["imitation"]["mean_distance_mm"],
        "imitation_distances_mm": report["imitation"]["distances_mm"],
        "retargeted_reward": report["retargeted_without_dsgmr"]["reward"],
        "retargeted_tip_mm": report["retargeted_without_dsgmr"]["mean_distance_mm"],
        "final_tip_mm_mean": rwr["final_mean_distance_mm_mean"],
        "final_tip_mm_worst": rwr["final_mean_distance_mm_worst"],
        "final_distances_mm": [run["distances_mm"] for run in finals],
        "final_reward_mean": rwr["final_reward_mean"],
        "final_reward_std": rwr["final_reward_std"],
        "convergence_iterations": rwr["convergence_iterations"],
        "fraction_converged_within_20": rwr["fraction_converged_within_20"],
        "mean_curve_convergence_iteration": rwr["mean_curve_convergence_iteration"],
        "last_improving_iteration": best_iteration,
        "reward_rose_in_every_run": rwr["reward_rose_in_every_run"],
        "n_failed_rollouts": rwr["n_failed_rollouts"],
        "poor": rwr["final_mean_distance_mm_mean"] > POOR_MM,
    }


def table(rows: list[dict]) -> str:
    lines = [
        "| demonstration | what it is | DS-GMR repr. RMS % (3-Gaussian policy %) "
        "| goals off workspace, max mm | imitation reward; tip mm | retargeted w/o DS-GMR "
        "reward; tip mm | final tip mm mean (worst) | final reward | convergence it. per run "
        "(mean curve) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in rows:
        s = row["summary"]
        poor = " **poor**" if s["poor"] else ""
        lines.append(
            f"| `{row['name']}` | {row['description']} | {s['reproduction_rms_percent']:.2f} "
            f"({s['policy_model_rms_percent']:.2f}) | {s['goal_workspace_max_mm']:.2f} | "
            f"{s['imitation_reward']:.3f}; {s['imitation_tip_mm']:.2f} | "
            f"{s['retargeted_reward']:.3f}; {s['retargeted_tip_mm']:.2f} | "
            f"{s['final_tip_mm_mean']:.2f} ({s['final_tip_mm_worst']:.2f}){poor} | "
            f"{s['final_reward_mean']:.3f} | "
            f"{', '.join(str(i) for i in s['convergence_iterations'])} "
            f"({s['mean_curve_convergence_iteration']}) |"
        )
    return "\n".join(lines) + "\n"


def run_one(out: pathlib.Path, name: str, args) -> dict:
    """One demonstration's experiment in ``out``/``name``: started, continued or re-read."""
    demo = REFERENCE if name == REFERENCE else str(recording_file(out, name))
    config = ExperimentConfig(
        demo=demo, runs=args.runs, iterations=args.iterations, evaluator=args.evaluator
    )
    folder = out / name
    started = (folder / "config.json").is_file()
    options = ReproduceOptions(workers=args.workers, resume=started, video=None, progress=False)
    report = reproduce(config, folder, options)
    description = (
        "the built-in octopus reach (the tuning reference)"
        if name == REFERENCE
        else recordings.RECORDINGS[name][1]
    )
    return {"name": name, "description": description, "summary": summarise(report)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, required=True)
    parser.add_argument("--evaluator", choices=EVALUATORS, default="physics")
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--iterations", type=int, default=ExperimentConfig().iterations)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--recordings", default=",".join(recordings.RECORDINGS))
    parser.add_argument("--no-octopus", action="store_true", help="skip the reference row")
    args = parser.parse_args(argv)
    for name in ("runs", "workers"):
        _positive_int(name, getattr(args, name))
    if args.iterations < 0:
        raise UserInputError(f"--iterations {args.iterations}; allowed: an integer >= 0")
    names = ([] if args.no_octopus else [REFERENCE]) + _names(args.recordings)
    rows = []
    for name in names:
        rows.append(run_one(args.out, name, args))
        print(table(rows[-1:]).splitlines()[-1], flush=True)
    settings = {k: getattr(args, k) for k in ("evaluator", "runs", "iterations", "workers")}
    atomic_write_json(args.out / "recordings_study.json", {"settings": settings, "rows": rows})
    atomic_write_text(args.out / "recordings_study.md", table(rows))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except UserInputError as error:
        print(f"recordings_study: {error}", file=sys.stderr)
        sys.exit(2)

"""The paper's Figure 13, like for like: 30 runs of RWR on the kinematic model and on physics.

Malekzadeh, Calinon et al. 2014, Figure 13: the reward of 30 runs against the self-refinement
iteration, from 20 random initial policies (36-D policy, 9-D goal) on the CC kinematic model;
most runs are near 1 within 2 iterations and all by about iteration 10-12.  This script draws
the same figure for the experiment (best reward so far per run, and their mean), on the
kinematic evaluator and on physics, and counts what the issue asks of it:

- kinematic: the runs whose best reward is >= ``TARGET_REWARD`` by iteration ``BY_ITERATION``;
- physics: the runs at 90 % of their final reward within 10 iterations (the report's
  ``convergence_iterations``), and the mean tip distance after ``AT_ROLLOUTS`` rollouts;
- why the kinematic search from isotropic draws is slower than the paper's (``first_step``):
  the first regression step is measured against the Gauss-Newton step of the exact Jacobian,
  and the search again with more initial policies (``N_INITIAL``), and with the initial spread
  along the directions that move the goal (``INITIAL_SHAPES``: the experiment's default
  ``goal``, and the paper's ``isotropic``; ``experiment.search.initial``).

The experiments run through ``stiffflop_learning.experiment.runner.reproduce``, each in its
own folder under ``--out`` (an interrupted study resumes; a finished one is only re-read).
``--physics DIR [DIR ...]`` reads finished ``stiffflop reproduce --runs 30`` folders (each row
named by its ``initial_shape`` and ``n_initial``) instead of running the default one (about 6
min at 2 workers).
Writes ``figure13.json``, ``figure13.md`` and ``figure13.png`` into ``--out``;
``docs/figure13.*`` come from it.

Usage: .venv/bin/python scripts/figure13.py --out results/figure13 [--physics DIR ...]
       [--workers 2] [--seed 0]
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from stiffflop_learning.experiment import task  # noqa: E402
from stiffflop_learning.experiment.config import (  # noqa: E402
    INITIAL_SHAPES,
    ExperimentConfig,
    read_json,
)
from stiffflop_learning.experiment.outputs.report import CONVERGENCE_FRACTION  # noqa: E402
from stiffflop_learning.experiment.rollouts.evaluators import (  # noqa: E402
    KinematicEvaluator,
    evaluate_policy,
)
from stiffflop_learning.experiment.runner import ReproduceOptions, reproduce  # noqa: E402
from stiffflop_learning.experiment.search.initial import JACOBIAN_STEP  # noqa: E402
from stiffflop_learning.experiment.search.search import RWR  # noqa: E402
from stiffflop_sim.atomic import atomic_write_json, atomic_write_text  # noqa: E402
from stiffflop_sim.errors import UserInputError  # noqa: E402

RUNS = 30  # the paper's
KINEMATIC_ITERATIONS = 40  # the paper's figure ends near 20; 40 shows where the slow runs go
TARGET_REWARD = 0.95  # the "near reward 1"
BY_ITERATION = 12  # the paper: all runs by about iteration 10-12
FAST_ITERATIONS = 10  # physics: 90 % of the final reward within this many iterations
AT_ROLLOUTS = 50  # physics: the mean tip distance at half the default budget
N_INITIAL = (20, 30, 40)  # initial policies: the paper's 20, the experiment's 30, 40 (39 draws)
# the experiment's goal-step trust region (its ball of 4 std, with its cap per direction), and
# none at all (the paper's step)
MAX_STEPS = (4.0, None)
PROBE_RUNS = 10  # first-step probe: the first runs' seeds
PANELS_PER_ROW = 3  # the figure wraps after three panels


def _experiment(config: ExperimentConfig, folder: pathlib.Path, workers: int) -> dict:
    """The report of ``config`` run in ``folder`` (resumed if unfinished, re-read if done)."""
    report = folder / "report.json"
    if report.is_file():
        return read_json(report)
    options = ReproduceOptions(
        workers=workers, video=None, progress=False, resume=(folder / "config.json").is_file()
    )
    return reproduce(config, folder, options)


def curves(report: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Best reward so far (runs, iterations + 1), its mean tip distance (mm), and each run's
    first iteration at 90 % of its final reward."""
    runs = report["methods"]["rwr"]["runs"]
    best = np.array([[it["reward"] for it in run["iterations"]] for run in runs])
    tips = np.array([[np.mean(it["distances_mm"]) for it in run["iterations"]] for run in runs])
    fast = np.array([int(np.argmax(b >= CONVERGENCE_FRACTION * b[-1])) for b in best])
    return best, tips, fast  # fast: on the iteration grid (the report's counts rollouts)


def counts(report: dict, n_initial: int) -> dict:
    best, tips, _ = curves(report)
    fast = np.asarray(report["methods"]["rwr"]["summary"]["convergence_iterations"])
    at = min(AT_ROLLOUTS - n_initial, best.shape[1] - 1)
    by = min(BY_ITERATION, best.shape[1] - 1)
    return {
        "runs": int(best.shape[0]),
        "iterations": int(best.shape[1] - 1),
        f"runs_at_{TARGET_REWARD}_by_iteration_{BY_ITERATION}": int(np.sum(best[:, by] >= 0.95)),
        f"best_reward_at_iteration_{BY_ITERATION}_min": float(best[:, by].min()),
        f"best_reward_at_iteration_{BY_ITERATION}_mean": float(best[:, by].mean()),
        f"runs_at_90pct_within_{FAST_ITERATIONS}": int(np.sum(fast <= FAST_ITERATIONS)),
        "iteration_at_90pct_median": float(np.median(fast)),
        f"tip_mm_mean_at_{AT_ROLLOUTS}_rollouts": float(tips[:, at].mean()),
        "final_reward_mean": float(best[:, -1].mean()),
        "final_tip_mm_mean": float(tips[:, -1].mean()),
        "final_tip_mm_worst": float(tips[:, -1].max()),
    }


def trust_region(config: ExperimentConfig, max_step: float | None) -> ExperimentConfig:
    """``config`` with the goal step's ball of ``max_step`` std and its own cap per direction,
    or, for None, neither (the paper's plain step)."""
    if max_step is None:
        return config.replace(rwr_max_step=None, rwr_direction_step=None)
    return config.replace(rwr_max_step=max_step)


def first_step(config: ExperimentConfig, runs: int = PROBE_RUNS) -> dict:
    """The first regression step of RWR against the Gauss-Newton step, on kinematics.

    After the initial batch, eq. (5) conditioned on g* moves the policy by
    Sigma_pg Sigma_gg^+ (g* - mu_g): on a linear map it reaches g* exactly, but only within the
    span of the n_initial - 1 random draws (19 of 36 dimensions), where the shortest policy
    change that does so is longer than the minimum-norm one over all 36.  Measured here: the
    step's length in natural-scale units and the goal error it leaves, against one
    Gauss-Newton step of the exact (finite-difference) Jacobian from the demonstration.
    """
    demo = task.demonstration(config)
    evaluator = KinematicEvaluator(demo.goal, config)
    scale = demo.natural_scale

    def goal(theta):
        return evaluate_policy(theta, demo.decoder, evaluator).goal

    start = goal(demo.policy)
    jacobian = np.stack(
        [
            (goal(demo.policy + JACOBIAN_STEP * scale * e) - start) / JACOBIAN_STEP
            for e in np.eye(demo.policy.size)
        ],
        axis=1,
    )
    newton = np.linalg.lstsq(jacobian, demo.goal - start, rcond=None)[0]
    newton_error = np.linalg.norm(goal(demo.policy + newton * scale) - demo.goal)
    rows = []
    for seed in np.random.SeedSequence(config.seed).spawn(config.runs)[:runs]:
        search = RWR(demo, config, seed)
        policies = search.ask(config.n_initial)
        search.tell(policies, [evaluate_policy(p, demo.decoder, evaluator) for p in policies])
        mean, _ = search.search.search_distribution()
        step = (mean - demo.policy) / scale
        rows.append((np.linalg.norm(step), np.linalg.norm(goal(mean) - demo.goal)))
    rows = np.array(rows)
    return {
        "runs": runs,
        "demo_error_mm": float(1e3 * np.linalg.norm(start - demo.goal)),
        "gauss_newton_step_length": float(np.linalg.norm(newton)),
        "gauss_newton_error_mm": float(1e3 * newton_error),
        "rwr_first_step_length": [float(v) for v in rows[:, 0]],
        "rwr_first_step_error_mm": [float(1e3 * v) for v in rows[:, 1]],
    }


def figure(panels: list[tuple[str, np.ndarray]], path: pathlib.Path) -> None:
    columns = min(len(panels), PANELS_PER_ROW)
    rows = -(-len(panels) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(5.2 * columns, 3.8 * rows), squeeze=False)
    for ax in axes.flat[len(panels) :]:
        ax.set_visible(False)
    for ax, (title, best) in zip(axes.flat[: len(panels)], panels, strict=True):
        iterations = np.arange(best.shape[1])
        for row in best:
            ax.plot(iterations, row, color="0.6", lw=0.7)
        ax.plot(iterations, best.mean(axis=0), color="k", lw=2.0, label="mean of 30 runs")
        ax.axhline(TARGET_REWARD, color="tab:red", lw=0.8, ls="--", label=f"r = {TARGET_REWARD}")
        ax.axvline(BY_ITERATION, color="tab:blue", lw=0.8, ls=":", label=f"it. {BY_ITERATION}")
        ax.set(title=title, xlabel="self-refinement iteration", ylabel="best reward so far")
        ax.set_ylim(0.55, 1.0)
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def table(rows: dict[str, dict]) -> str:
    lines = [
        f"| experiment | runs >= {TARGET_REWARD} by it. {BY_ITERATION} | best at it. "
        f"{BY_ITERATION} (min / mean) | runs at 90 % within {FAST_ITERATIONS} it. | "
        f"tip at {AT_ROLLOUTS} rollouts (mm) | final reward | final tip mean / worst (mm) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, c in rows.items():
        lines.append(
            f"| {name} | {c[f'runs_at_{TARGET_REWARD}_by_iteration_{BY_ITERATION}']} / {c['runs']} "
            f"| {c[f'best_reward_at_iteration_{BY_ITERATION}_min']:.3f} / "
            f"{c[f'best_reward_at_iteration_{BY_ITERATION}_mean']:.3f} "
            f"| {c[f'runs_at_90pct_within_{FAST_ITERATIONS}']} / {c['runs']} "
            f"| {c[f'tip_mm_mean_at_{AT_ROLLOUTS}_rollouts']:.2f} | {c['final_reward_mean']:.3f} "
            f"| {c['final_tip_mm_mean']:.2f} / {c['final_tip_mm_worst']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, required=True)
    parser.add_argument(
        "--physics", type=pathlib.Path, nargs="+", help="finished 30-run reproduce folders"
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.workers < 1 or args.seed < 0:
        raise UserInputError(f"--workers {args.workers} --seed {args.seed}; allowed: >= 1, >= 0")
    args.out.mkdir(parents=True, exist_ok=True)
    base = ExperimentConfig(runs=RUNS, seed=args.seed)
    kinematic = base.replace(evaluator="kinematic", iterations=KINEMATIC_ITERATIONS)

    rows, reports = {}, {}
    for shape in INITIAL_SHAPES:
        for n in N_INITIAL:
            for max_step in MAX_STEPS:
                config = trust_region(
                    kinematic.replace(n_initial=n, n_best=max(base.n_best, n), initial_shape=shape),
                    max_step,
                )
                name = f"kinematic, {shape} spread, {n} initial policies, trust region {max_step}"
                folder = args.out / f"kinematic_{shape}_n{n}_step{max_step}"
                reports[name] = _experiment(config, folder, args.workers)
                rows[name] = counts(reports[name], n)
    if args.physics:
        physics = [read_json(folder / "report.json") for folder in args.physics]
    else:
        physics = [_experiment(base, args.out / "physics", args.workers)]
    panels = []
    for report in physics:
        run_config = ExperimentConfig.from_json(report["config"])  # an older one: isotropic
        n, shape = run_config.n_initial, run_config.initial_shape
        rows[f"physics, {shape} spread, {n} initial policies"] = counts(report, n)
        panels.append((f"physics (MuJoCo), {shape}, {n} initial", curves(report)[0]))
    probes = {
        f"{shape} spread, trust region {s}": first_step(
            trust_region(kinematic.replace(n_initial=20, initial_shape=shape), s)
        )  # the span of the paper's 19 draws
        for shape in INITIAL_SHAPES
        for s in MAX_STEPS
    }
    kinematic_panels = [
        (
            f"kinematic (the paper's model), {shape}, 20 initial",
            curves(reports[f"kinematic, {shape} spread, 20 initial policies, trust region 4.0"])[0],
        )
        for shape in INITIAL_SHAPES
    ]
    figure([*kinematic_panels, *panels], args.out / "figure13.png")
    atomic_write_json(args.out / "figure13.json", {"experiments": rows, "first_step": probes})
    text = table(rows) + "\n"
    for name, probe in probes.items():
        steps = np.array(probe["rwr_first_step_length"])
        errors = np.array(probe["rwr_first_step_error_mm"])
        text += (
            f"- first regression step, {name} (kinematic, 20 initial policies, runs 0-"
            f"{probe['runs'] - 1}): length {steps.min():.2f}-{steps.max():.2f} in natural-scale "
            f"units, goal error {errors.min():.1f}-{errors.max():.1f} mm\n"
        )
    text += (
        f"- one Gauss-Newton step of the exact Jacobian: length "
        f"{probe['gauss_newton_step_length']:.2f}, goal error {probe['gauss_newton_error_mm']:.1f} "
        f"mm (the demonstration: {probe['demo_error_mm']:.1f} mm)\n"
    )
    atomic_write_text(args.out / "figure13.md", text)
    print(text)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except UserInputError as error:
        sys.exit(f"figure13: error: {error}")

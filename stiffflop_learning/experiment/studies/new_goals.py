"""New goals without new rollouts: the refined eq. (5) model conditioned on goals it never saw.

A finished ``stiffflop reproduce`` folder holds, per RWR run, every rollout's policy and the
goal it achieved (the tips at t = 0.2, 0.5, 1, 9-D, m).  Those pairs do not depend on the goal
the search was refined for; only their rewards do.  For each new goal g' (``--goals``, a .npz)
this module measures, on the folder's evaluator (physics by default):

- ``zero_rollouts``: the policy of ``search.ConditionedRWR``'s rollout 0, the refined samples
  rescored for g', eq. (5) refitted and conditioned on g' (``RWRSearch.for_goal``); no rollout
  for g' went into it (the one rollout measures it);
- ``conditioned``: the best of that rollout and ``iterations`` (10) further RWR iterations
  started from that model;
- ``fresh_equal_budget``: RWR afresh from the imitation (the experiment's own start: rollout 0
  the imitation, then random policies around it), cut at the same 1 + iterations rollouts;
- ``fresh``: the same fresh search at its usual budget, ``n_initial`` + iterations;
- ``imitation`` and ``best_on_record`` (the sample on record nearest g'; no rollout).

"Best" is the rollout of the highest reward; tip distances are to g', in mm.

Goal ridge.  A refined search's kept samples lie near the old goal (median 0.3-3.7 mm from it,
std 0.06-1.3 mm per goal coordinate: 4 kinematic runs and one physics run of 80 iterations),
so g' lies 10-100 of their std outside them and the linear regression extrapolates.  The
goal block gets a ridge of ``GOAL_RIDGE`` = 1 mm std (Sigma0_goal = (1 mm)^2 I,
``--goal-ridge-mm``), the smallest tried with which the zero-rollout policy beat the imitation
for every goal.  Measured on kinematic rollouts (4 refined runs x 8 goals: shifts of 5, 10,
20 mm along x and along y, rotations of 10 and 30 deg), mean tip distance of the zero-rollout
policy: 25.8 mm with no ridge (9 of 32 closer than the imitation's 15.9 mm), 12.0 mm at 0.5 mm
(30/32), 12.9 mm at 1 mm (32/32), 14.0 mm at 2 mm, 14.8 mm at 5 mm; after 10 iterations 11.7,
9.3, 9.2, 10.5, 13.9 mm, against 15.2 mm for a fresh start at the same budget.
Commands: ``docs/new_goals.md``.

Outputs in ``--out``: report.json and goals/NNN.json (one per goal, written as it finishes;
a rerun with ``--resume`` keeps those whose settings match and measures the rest).
"""

from __future__ import annotations

import dataclasses
import pathlib
import shutil

import numpy as np

from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig, read_config, read_json
from stiffflop_learning.experiment.rollouts.evaluators import Rollout, make_evaluator
from stiffflop_learning.experiment.rollouts.pool import RolloutPool
from stiffflop_learning.experiment.search.history import load_rwr_search
from stiffflop_learning.experiment.search.search import RWR, ConditionedRWR
from stiffflop_learning.experiment.studies import contextual_goals
from stiffflop_learning.rwr_regression import reward_from_distances
from stiffflop_sim.atomic import atomic_write_json, atomic_write_npz, read_npz
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.output import check_writable, out_file
from stiffflop_sim.params import DEFAULT

__all__ = [
    "GOAL_RIDGE",
    "NewGoalsSettings",
    "measure_new_goals",
    "octopus_goal_variants",
    "read_goals",
    "rescore",
    "write_goals",
]

GOAL_RIDGE = 1e-3  # m, std of the goal-block ridge (module docstring)
GOALS_DIR = "goals"
REPORT = "report.json"
REPORT_FORMAT = "stiffflop-new-goals"
REPORT_VERSION = 1


# ---- goals files ---------------------------------------------------------------------------
def octopus_goal_variants(
    goal, *, shifts_mm=(5.0, 10.0, 20.0), direction=(1.0, 0.0, 0.0), angles_deg=(10.0, 30.0)
) -> tuple[list[str], np.ndarray]:
    """The 9-D goal (three tips, base frame, m) shifted by ``shifts_mm`` along ``direction``
    and rotated about the base axis z (right-handed) by ``angles_deg``: (names, (n, 9))."""
    tips = np.asarray(goal, dtype=float).reshape(3, 3)
    unit = np.asarray(direction, dtype=float)
    unit = unit / np.linalg.norm(unit)
    names, goals = [], []
    for shift in shifts_mm:
        names.append(f"shift {shift:g} mm along {np.round(unit, 3).tolist()}")
        goals.append((tips + 1e-3 * shift * unit).ravel())
    for angle in angles_deg:
        c, s = np.cos(np.radians(angle)), np.sin(np.radians(angle))
        rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        names.append(f"rotate {angle:g} deg about the base axis")
        goals.append((tips @ rotation.T).ravel())
    return names, np.array(goals)


def write_goals(path, goals, names=None) -> pathlib.Path:
    """A goals file: ``goals`` (n, 9) m and ``names`` (n,) strings."""
    goals = np.asarray(goals, dtype=float)
    names = [f"goal {i}" for i in range(len(goals))] if names is None else list(names)
    return atomic_write_npz(path, goals=goals, names=np.array(names, dtype=str))


def read_goals(path, max_reach: float) -> tuple[list[str], np.ndarray]:
    """(names, goals (n, 9) m) from a .npz with ``goals`` (and optionally ``names``).

    Refused with one line: unreadable, no ``goals``, not (n, 9), not finite, or a tip farther
    from the base than ``max_reach`` m (the fully elongated arm's length: no shape reaches it;
    a goal in mm lands here)."""
    path = pathlib.Path(path)
    arrays = read_npz(path, f"--goals {path} is ")  # a missing file too: one line
    if "goals" not in arrays:
        raise UserInputError(f"--goals {path} has no array 'goals' (has {sorted(arrays)})")
    if arrays["goals"].dtype.kind not in "iuf":  # text, bools, complex: not a position in m
        raise UserInputError(
            f"--goals {path}: 'goals' is not numeric ({arrays['goals'].dtype}); allowed: numbers "
            "(m)"
        )
    goals = arrays["goals"].astype(float)
    names = [str(n) for n in np.ravel(arrays["names"])] if "names" in arrays else None
    if goals.ndim == 1 and goals.size == 9:
        goals = goals[None]
    if goals.ndim != 2 or goals.shape[1] != 9 or goals.shape[0] == 0:
        raise UserInputError(
            f"--goals {path}: 'goals' has shape {goals.shape}; allowed: (n, 9), n >= 1 (the tips "
            "at t = 0.2, 0.5, 1 in m, base frame)"
        )
    if not np.all(np.isfinite(goals)):
        rows = sorted({int(i) for i in np.argwhere(~np.isfinite(goals))[:, 0]})
        raise UserInputError(f"--goals {path}: goals {rows} are not finite")
    reach = np.linalg.norm(goals.reshape(-1, 3, 3), axis=-1).max(axis=-1)
    if np.any(reach > max_reach):
        i = int(np.argmax(reach))
        raise UserInputError(
            f"--goals {path}: goal {i} has a tip {reach[i]:.3g} m from the base; allowed: at "
            f"most {max_reach:.3g} m, the fully elongated arm (goals are in m)"
        )
    if names is None or len(names) != len(goals):
        names = [f"goal {i}" for i in range(len(goals))]
    return names, goals


def max_reach(n_modules: int) -> float:
    """The fully elongated arm's length, m: K L0 (1 + max elongation) from params."""
    robot = task.robot_limits(DEFAULT.replace(n_modules=n_modules))
    return robot.n_modules * robot.rest_length * (1.0 + robot.max_elongation)


# ---- measurement ---------------------------------------------------------------------------
def rescore(rollout: Rollout, goal: np.ndarray, delta: float) -> Rollout:
    """The same rollout scored against another desired goal (a failed one stays failed)."""
    if not rollout.ok:
        return rollout
    distances = np.linalg.norm(rollout.goal.reshape(3, 3) - goal.reshape(3, 3), axis=-1)
    reward = float(reward_from_distances(distances, delta))
    return dataclasses.replace(rollout, distances=distances, reward=reward, record=None)


def _summary(rollouts: list[Rollout]) -> dict:
    rewards = np.array([r.reward for r in rollouts])
    best = rollouts[int(np.argmax(rewards))]
    best_so_far = np.maximum.accumulate(rewards)
    return {
        "rollouts": len(rollouts),
        "best_reward": float(best.reward),
        "distances_mm": (1e3 * best.distances).tolist(),
        "mean_distance_mm": float(1e3 * np.mean(best.distances)),
        "best_reward_so_far": best_so_far.tolist(),
        "failed": int(sum(not r.ok for r in rollouts)),
    }


def _one_goal(goal, seed, source, demo, config, pool, imitation, settings, conditioning) -> dict:
    """Both searches for one goal, in lockstep (their rollouts share the pool's batches);
    ``conditioning``: the (delta, goal ridge) that eq. (5) is refitted with for the goal, and
    the contextual policy (or None) whose answer for the goal is rollout 0."""
    seed_cond, seed_fresh = seed.spawn(2)
    iterations = settings.iterations
    delta, ridge, contextual = conditioning
    first = None if contextual is None else contextual.policy_for(goal)[0]
    arms = {
        "conditioned": ConditionedRWR(source, goal, delta, ridge, seed_cond, first),
        "fresh": RWR(demo, config, seed_fresh, desired_goal=goal),
    }
    budget = config.n_initial + iterations  # both: the fresh search's usual budget
    done: dict[str, list[Rollout]] = {name: [] for name in arms}
    while True:
        batch = [
            (name, policy)
            for name, search in arms.items()
            if len(done[name]) < budget
            for policy in search.ask(budget - len(done[name]))
        ]
        if not batch:
            break
        is_demo = [np.array_equal(p, demo.policy) for _, p in batch]
        simulated = iter(pool.map([p for (_, p), d in zip(batch, is_demo, strict=True) if not d]))
        results = [imitation if d else next(simulated) for d in is_demo]
        for name, search in arms.items():
            mine = [
                (p, rescore(r, goal, config.delta))
                for (n, p), r in zip(batch, results, strict=True)
                if n == name
            ]
            if mine:
                search.tell([p for p, _ in mine], [r for _, r in mine])
                done[name] += [r for _, r in mine]
    cond, fresh = done["conditioned"], done["fresh"]
    record = np.linalg.norm(source.goals.reshape(-1, 3, 3) - goal.reshape(3, 3), axis=-1)
    nearest = int(np.argmin(record.mean(axis=1)))
    return {
        "imitation": _summary([rescore(imitation, goal, config.delta)]),
        "best_on_record": {
            "sample": nearest,
            "distances_mm": (1e3 * record[nearest]).tolist(),
            "mean_distance_mm": float(1e3 * record[nearest].mean()),
        },
        "zero_rollouts": _summary(cond[:1]),
        "conditioned": _summary(cond[: 1 + iterations]),
        "fresh_equal_budget": _summary(fresh[: 1 + iterations]),
        "conditioned_full_budget": _summary(cond),
        "fresh": _summary(fresh),
    }


def _best_run(source_dir: pathlib.Path, config: ExperimentConfig) -> int:
    rewards = [load_rwr_search(source_dir, i).rewards.max() for i in range(config.runs)]
    return int(np.argmax(rewards))


def _prepare(out_dir: pathlib.Path, resume: bool, force: bool) -> None:
    if out_dir.exists() and not out_dir.is_dir():
        raise UserInputError(f"--out {out_dir} exists and is not a folder")
    if resume and force:
        raise UserInputError("--resume continues a folder and --force starts it afresh: pick one")
    if force:
        (out_dir / REPORT).unlink(missing_ok=True)
        shutil.rmtree(out_dir / GOALS_DIR, ignore_errors=True)
    if out_dir.is_dir() and any(out_dir.iterdir()) and not resume:
        raise UserInputError(
            f"--out {out_dir} is not empty; choose a new folder, pass --resume to keep its "
            "finished goals, or --force to start afresh"
        )
    check_writable(out_dir)


@dataclasses.dataclass(frozen=True, kw_only=True)
class NewGoalsSettings:
    """What ``measure_new_goals`` measures, besides the goals: recorded in every goal's file
    and its report (``settings``), and compared on resume.  ``iterations`` and ``goal_ridge``
    are checked when made, ``run`` and ``evaluator`` against the source folder (one
    ``UserInputError`` line each, naming the command line's option).

    Fields (keyword-only)
    ---------------------
    iterations : RWR iterations after the zero-rollout policy (default 10).
    run : which RWR run of the source folder (default None: its best).
    seed : seed of the new searches' ``SeedSequence`` (default 0).
    evaluator : "physics" or "kinematic" rollouts (default None: the source folder's).
    goal_ridge : m, std of the goal-block ridge (default None: the source's, ``GOAL_RIDGE`` for
        a reproduce folder, the policy's own for a contextual one; module docstring).
    """

    iterations: int = 10
    run: int | None = None
    seed: int = 0
    evaluator: str | None = None
    goal_ridge: float | None = None

    def __post_init__(self) -> None:
        iterations, goal_ridge = self.iterations, self.goal_ridge
        if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 0:
            raise UserInputError(f"--iterations {iterations!r}; must be an integer >= 0")
        if goal_ridge is not None and not (np.isfinite(goal_ridge) and goal_ridge >= 0.0):
            raise UserInputError(f"--goal-ridge-mm {1e3 * goal_ridge!r}; must be finite and >= 0")


def measure_new_goals(
    source_dir,
    goals_path,
    out_dir,
    settings: NewGoalsSettings | None = None,
    *,
    workers: int = 1,
    resume: bool = False,
    force: bool = False,
    progress: bool = False,
) -> dict:
    """Measure every goal of ``goals_path`` from a refined RWR run of the experiment in
    ``source_dir`` as ``settings`` say (default ``NewGoalsSettings()``); writes
    ``out_dir``/report.json, returns it.  ``workers`` processes run the rollouts; ``resume``
    keeps the finished goals in ``out_dir``, ``force`` starts it afresh; ``progress`` prints a
    line per goal."""
    settings = NewGoalsSettings() if settings is None else settings
    source_dir, out_dir = pathlib.Path(source_dir), pathlib.Path(out_dir)
    config = read_config(source_dir)
    if config is None:
        raise UserInputError(f"{source_dir} holds no config.json: not a reproduce output folder")
    if "rwr" not in config.methods:
        raise UserInputError(f"{source_dir} ran method {config.method!r}; new goals need RWR")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise UserInputError(f"--workers {workers!r}; must be an integer >= 1")
    run = settings.run
    if run is not None and not (isinstance(run, int) and 0 <= run < config.runs):
        raise UserInputError(f"--run {run!r}; allowed: 0 .. {config.runs - 1} ({source_dir})")
    if settings.evaluator is not None:
        config = config.replace(evaluator=settings.evaluator)  # checked by ExperimentConfig
    names, goals = read_goals(goals_path, max_reach(config.n_modules))
    contextual = (source_dir / contextual_goals.STATE).is_file()
    if contextual:  # a contextual policy: its samples, with its own bandwidth and ridge
        if run is not None:
            raise UserInputError(f"--run {run!r}: {source_dir} holds a contextual policy, no runs")
        policy, _ = contextual_goals.load_contextual(source_dir)
        source = policy.as_rwr_search()  # its samples, for the iterations after rollout 0
        delta, ridge = policy.settings.delta, policy.settings.sigma0_goal
    else:
        run, policy = _best_run(source_dir, config) if run is None else run, None
        source = load_rwr_search(source_dir, run)
        delta, ridge = config.delta, GOAL_RIDGE
    ridge = ridge if settings.goal_ridge is None else settings.goal_ridge
    _prepare(out_dir, resume, force)
    recorded = {  # the settings, as each goal's file and the report record them
        "source": str(source_dir.resolve()),
        "source_kind": "contextual" if contextual else "reproduce",
        "run": run,
        "source_samples": source.n_samples,
        "delta_per_m": delta,
        "iterations": settings.iterations,
        "seed": settings.seed,
        "goal_ridge_m": ridge,
        "config": config.to_json(),
    }
    demo = task.demonstration(config)
    seeds = np.random.SeedSequence(settings.seed).spawn(len(goals))
    rows = []
    with RolloutPool(
        demo.decoder, make_evaluator(config, demo.goal), workers, keep_records=False
    ) as pool:
        imitation = pool.map([demo.policy])[0]
        for i, (name, goal) in enumerate(zip(names, goals, strict=True)):
            path = out_dir / GOALS_DIR / f"{i:03d}.json"
            key = {"settings": recorded, "name": name, "goal_m": goal.tolist()}
            if path.is_file():
                stored = read_json(path)
                if {k: stored.get(k) for k in key} == key:
                    rows.append(stored)
                    continue
            row = key | _one_goal(
                goal,
                seeds[i],
                source,
                demo,
                config,
                pool,
                imitation,
                settings,
                (delta, ridge, policy),
            )
            atomic_write_json(path, row)
            rows.append(row)
            if progress:
                print(f"{name}: {_line(row)}")
    report = {
        "format": REPORT_FORMAT,
        "version": REPORT_VERSION,
        "settings": recorded,
        "goals": [{k: v for k, v in row.items() if k != "settings"} for row in rows],
        "summary": _overall(rows),
    }
    atomic_write_json(out_dir / REPORT, report)
    return report


MEASURES = (
    "imitation",
    "best_on_record",
    "zero_rollouts",
    "conditioned",
    "fresh_equal_budget",
    "conditioned_full_budget",
    "fresh",
)


def _line(row: dict) -> str:
    return ", ".join(
        f"{k} ({row[k].get('rollouts', 0)} rollouts) {row[k]['mean_distance_mm']:.2f} mm"
        for k in MEASURES
    )


def _overall(rows: list[dict]) -> dict:
    out = {
        f"{k}_mean_distance_mm": float(np.mean([r[k]["mean_distance_mm"] for r in rows]))
        for k in MEASURES
    }
    for baseline in ("imitation", "fresh_equal_budget", "fresh"):
        for k in ("zero_rollouts", "conditioned", "conditioned_full_budget"):
            wins = sum(r[k]["mean_distance_mm"] < r[baseline]["mean_distance_mm"] for r in rows)
            out[f"{k}_better_than_{baseline}"] = f"{wins}/{len(rows)}"
    return out


# ---- command line --------------------------------------------------------------------------
def add_arguments(parser):
    """Options of ``stiffflop new-goals``."""
    parser.add_argument(
        "--from",
        dest="source",
        type=pathlib.Path,
        required=True,
        help="a finished `stiffflop reproduce` output folder (RWR), or a `stiffflop "
        "contextual-goals` folder (its contextual policy)",
    )
    parser.add_argument(
        "--goals",
        type=pathlib.Path,
        default=None,
        help=".npz with 'goals' (n, 9) m: the tips at t = 0.2, 0.5, 1",
    )
    parser.add_argument(
        "--write-goals",
        type=pathlib.Path,
        default=None,
        metavar="FILE",
        help="write the octopus goal shifted by 5, 10, 20 mm along x and "
        "rotated by 10, 30 deg about the base axis to FILE, and stop",
    )
    parser.add_argument("--out", type=pathlib.Path, default=None, help="output folder")
    parser.add_argument(
        "--iterations",
        type=int,
        default=10,
        help="RWR iterations after the zero-rollout policy (default: 10)",
    )
    parser.add_argument(
        "--run", type=int, default=None, help="which RWR run of --from (default: its best)"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the new searches (default: 0)")
    parser.add_argument("--workers", type=int, default=1, help="processes (default: 1)")
    parser.add_argument(
        "--evaluator",
        choices=("physics", "kinematic"),
        default=None,
        help="rollouts (default: the folder's)",
    )
    parser.add_argument(
        "--goal-ridge-mm",
        type=float,
        default=None,
        help=f"std of the goal-block ridge, mm (default: {1e3 * GOAL_RIDGE:g} for a reproduce "
        "folder, a contextual policy's own for a contextual-goals folder)",
    )
    parser.add_argument("--resume", action="store_true", help="keep the finished goals in --out")
    parser.add_argument("--force", action="store_true", help="start --out afresh")
    parser.add_argument("--quiet", dest="progress", action="store_false", help="no line per goal")
    return parser


def main(args) -> int:
    """Run from parsed arguments; UserInputError for bad options (one line, exit 2)."""
    if args.write_goals is not None:
        given = [
            option
            for option, value in (("--goals", args.goals), ("--out", args.out))
            if value is not None
        ]
        if given:
            raise UserInputError(
                f"--write-goals FILE only writes the goal file and stops; it does not take "
                f"{' or '.join(given)} (run again with --goals FILE --out DIR to measure them)"
            )
        out_file(args.write_goals, force=True, option="--write-goals")
        config = read_config(args.source)
        if config is None:
            raise UserInputError(f"{args.source} holds no config.json: not a reproduce folder")
        names, goals = octopus_goal_variants(task.demonstration(config).goal)
        write_goals(args.write_goals, goals, names)
        print(f"wrote {len(goals)} goals to {args.write_goals}")
        return 0
    if args.goals is None or args.out is None:
        raise UserInputError("new-goals needs --goals FILE and --out DIR (or --write-goals FILE)")
    settings = NewGoalsSettings(
        iterations=args.iterations,
        run=args.run,
        seed=args.seed,
        evaluator=args.evaluator,
        goal_ridge=None if args.goal_ridge_mm is None else 1e-3 * args.goal_ridge_mm,
    )
    report = measure_new_goals(
        args.source,
        args.goals,
        args.out,
        settings,
        workers=args.workers,
        resume=args.resume,
        force=args.force,
        progress=args.progress,
    )
    print(
        ", ".join(
            f"{k} {v:.2f}" if isinstance(v, float) else f"{k} {v}"
            for k, v in report["summary"].items()
        )
    )
    return 0


def run_as_script(add, run, doc: str) -> None:
    """``python -m`` entry of an experiment module: parse, run, refusals on one line, exit."""
    import argparse
    import sys

    parser = add(argparse.ArgumentParser(description=doc.splitlines()[0]))
    try:
        sys.exit(run(parser.parse_args()))
    except UserInputError as error:  # as ``stiffflop_sim.cli`` does: one line, exit 2
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)


if (
    __name__ == "__main__"
):  # python -m stiffflop_learning.experiment.studies.new_goals, until the CLI has it
    run_as_script(add_arguments, main, __doc__)

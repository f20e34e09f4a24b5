"""Goals anywhere within a radius of the demonstration's, at no new rollout: a contextual
policy trained on goals drawn around it (``stiffflop_learning.contextual``), measured against a
fresh search per goal at the same total budget.

``stiffflop contextual-goals --out DIR`` (or ``python -m`` this module):

1. **Held-out goals.**  ``test_goals`` goals of the family (the octopus reach's three tips
   translated together within ``radius``, ``contextual.GoalFamily``) from their own seed: no
   training goal is one of them.  With ``reachable`` (the default) only goals whose three tips
   lie in the arm's pressure-feasible static workspace are kept (within ``workspace.REACHED``,
   ``goals.goal_to_workspace``); the others are drawn again, and the report says how many.
   The training goals are the whole family: a check costs seconds per goal.
2. **Training.**  ``budget`` rollouts on the experiment's evaluator (physics by default; or
   ``train_on``), in rounds of ``batch``: a goal drawn from the family per rollout, a policy
   for it from ``ContextualRWR.ask``, every achieved goal told.  The search's state is written
   after every round (``contextual.json``), so an interrupted run resumes where it stopped.
   ``--train-on kinematic`` trains on the paper's model (2000 rollouts in seconds) and
   measures on the physics: on most reachable goals the physics tip lies within 0.02-0.4 mm of
   the kinematic one for the same policy, but not on all (``docs/contextual.md``).
3. **The curve.**  At ``n_initial`` rollouts and then every ``every``, the contextual policy's
   mean for each held-out goal is rolled out once on the experiment's evaluator (physics by
   default; not told: no training sample) and its mean tip distance to that goal recorded
   (``curve.json``).  The last point is the figure: the
   accuracy at 0 new rollouts after ``budget`` training rollouts.
4. **A fresh search per goal** at the same total budget (``--fresh``, on by default): for each
   held-out goal, the experiment's RWR from the imitation (rollout 0 the imitation, then
   ``n_initial`` random policies, then one per iteration) for ``budget // test_goals``
   rollouts, its best rollout's mean tip distance (``fresh/NNN.json``, one per goal).

Writes ``config.json``, ``study.json`` (these settings, compared on ``--resume``),
``held_out.json``, ``contextual.json``, ``curve.json``, ``fresh/`` and ``report.json`` into
``--out``.
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys

import numpy as np

from stiffflop_learning.contextual import (
    EXPLORATIONS,
    SETTINGS_ADDED,
    ContextualRWR,
    ContextualSettings,
    GoalFamily,
)
from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig, read_config, read_json
from stiffflop_learning.experiment.rollouts.evaluators import make_evaluator
from stiffflop_learning.experiment.rollouts.kinematic_stack import evaluate_policies
from stiffflop_learning.experiment.rollouts.pool import RolloutPool
from stiffflop_learning.experiment.search.initial import initial_covariance
from stiffflop_learning.experiment.search.search import RWR
from stiffflop_learning.pipeline import goal_distances
from stiffflop_sim.atomic import atomic_write_json
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.output import check_writable

__all__ = ["ContextualStudy", "add_arguments", "load_contextual", "main", "measure"]

STUDY_FORMAT = "stiffflop-contextual-goals"
STUDY_VERSION = 1
STATE = "contextual.json"
CURVE = "curve.json"
STUDY = "study.json"
REPORT = "report.json"
FRESH_DIR = "fresh"
HELD_OUT = "held_out.json"


@dataclasses.dataclass(frozen=True, kw_only=True)
class ContextualStudy:
    """What ``measure`` runs (module docstring).  Checked when made: one ``UserInputError``
    line naming the command line's option.

    budget : training rollouts (default 2000).
    batch : rollouts per round (default 50): the goals of a round are asked for from one fit.
    radius : m, how far the family's goals move (default 0.02, the issue's 20 mm).
    test_goals : held-out goals (default 20).
    every : rollouts between two points of the curve (default 250).
    fresh : run the fresh search per goal (default True).
    reachable : held-out goals only inside the static workspace (default True).
    train_on : the training rollouts' evaluator: None (default: the experiment's), or
        "kinematic" (the paper's model, a rollout in microseconds) or "physics".  The curve and
        the fresh searches are measured on the experiment's evaluator.
    seed, test_seed : the training's and the held-out goals' seeds (default 0 and 1).
    settings : the contextual policy's (``ContextualSettings``).
    """

    budget: int = 2000
    batch: int = 50
    radius: float = 0.02
    test_goals: int = 20
    every: int = 250
    fresh: bool = True
    reachable: bool = True
    train_on: str | None = None
    seed: int = 0
    test_seed: int = 1
    settings: ContextualSettings = dataclasses.field(default_factory=ContextualSettings)

    def __post_init__(self) -> None:
        for option, name, low in (
            ("--batch", "batch", 1),
            ("--test-goals", "test_goals", 1),
            ("--every", "every", 1),
            ("--seed", "seed", 0),
            ("--test-seed", "test_seed", 0),
        ):
            _check_int(option, getattr(self, name), low)
        _check_int("--budget", self.budget, self.settings.n_initial)
        if self.every % self.batch:
            raise UserInputError(
                f"--every {self.every} is not a multiple of --batch {self.batch}; the curve's "
                "points fall where rounds end"
            )
        if self.train_on not in (None, "kinematic", "physics"):
            raise UserInputError(
                f"--train-on {self.train_on!r}; allowed: kinematic, physics (or None: the "
                "experiment's evaluator)"
            )
        if not (np.isfinite(self.radius) and self.radius > 0):
            raise UserInputError(f"--radius-mm {1e3 * self.radius!r}; must be finite and > 0")
        if self.fresh and self.budget // self.test_goals < 2:
            raise UserInputError(
                f"--budget {self.budget} over --test-goals {self.test_goals} leaves "
                f"{self.budget // self.test_goals} rollouts per fresh search; allowed: >= 2 "
                "(or --no-fresh)"
            )

    def to_json(self) -> dict:
        blob = dataclasses.asdict(self)
        blob["settings"] = dataclasses.asdict(self.settings)
        return blob

    @property
    def per_goal(self) -> int:
        """The fresh search's rollouts per held-out goal: the same total budget."""
        return self.budget // self.test_goals


def _check_int(option: str, value, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise UserInputError(f"{option} {value!r}; must be an integer >= {low}")


# ---- the search's state ----------------------------------------------------------------------
def _to_json(state: dict) -> dict:
    return {k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in state.items()}


def save_contextual(out_dir: pathlib.Path, search: ContextualRWR, failed: int) -> None:
    """The search's state and its failed rollouts, atomically (``contextual.json``)."""
    atomic_write_json(out_dir / STATE, {"search": _to_json(search.state_dict()), "failed": failed})


def load_contextual(folder) -> tuple[ContextualRWR, int]:
    """(the contextual policy, its failed rollouts) of a ``contextual-goals`` folder."""
    path = pathlib.Path(folder) / STATE
    blob = read_json(path)
    try:
        return ContextualRWR.from_state_dict(blob["search"]), int(blob["failed"])
    except (KeyError, TypeError, ValueError) as error:
        raise UserInputError(f"{path} is not a contextual policy's state: {error}") from None


def new_search(config: ExperimentConfig, demo, study: ContextualStudy) -> ContextualRWR:
    """The contextual policy at the experiment's start: its noise, spread (``config``'s
    ``initial_shape``) and demonstration."""
    return ContextualRWR(
        demo.policy,
        sigma0_policy=config.sigma0 * demo.natural_scale,
        initial_sigma=initial_covariance(demo, config),
        settings=study.settings,
        seed=np.random.SeedSequence(study.seed),
    )


# ---- the measurement --------------------------------------------------------------------------
MAX_DRAWS_PER_GOAL = 20  # a family with fewer than 1 in 20 goals reachable is refused


def _read_held_out(path, study) -> dict:
    """The held-out goals of another study's held_out.json, checked (one line if not)."""
    blob = read_json(pathlib.Path(path))
    goals = np.asarray(blob.get("goals_m", []) if isinstance(blob, dict) else [], dtype=float)
    if goals.shape != (study.test_goals, 9) or not np.all(np.isfinite(goals)):
        raise UserInputError(
            f"--held-out {path}: goals of shape {goals.shape}; allowed: ({study.test_goals}, 9) "
            "finite, m (a contextual-goals folder's held_out.json with --test-goals as many)"
        )
    return {k: blob.get(k) for k in ("goals_m", "drawn", "workspace_mm")}


def _held_out(config, demo, family, study) -> tuple[np.ndarray, int, list]:
    """(held-out goals (n, 9), candidates drawn, their tips' distances to the workspace in mm)."""
    rng = np.random.default_rng(np.random.SeedSequence(study.test_seed))
    if not study.reachable:
        return family.draw(rng, study.test_goals), study.test_goals, []
    from stiffflop_learning.experiment.goals import goal_to_workspace
    from stiffflop_learning.experiment.rollouts.evaluators import experiment_arm
    from stiffflop_sim.probes.workspace import REACHED

    _, controller, _ = experiment_arm(config)
    kept, distances, drawn = [], [], 0
    while len(kept) < study.test_goals:
        if drawn >= MAX_DRAWS_PER_GOAL * study.test_goals:
            raise UserInputError(
                f"{len(kept)} of {drawn} goals within --radius-mm {1e3 * study.radius:g} lie in "
                "the arm's workspace; allowed: 1 in "
                f"{MAX_DRAWS_PER_GOAL} at least (a smaller radius, or --all-goals)"
            )
        goal = family.draw(rng, 1)[0]
        drawn += 1
        distance = goal_to_workspace(controller, goal, demo.cc_retargeted)
        if distance.max() <= REACHED:
            kept.append(goal)
            distances.append((1e3 * distance).tolist())
    return np.array(kept), drawn, distances


def _distances_mm(rollouts, goals) -> list:
    """Mean tip distance (mm) of each rollout to its goal; NaN where the rollout failed."""
    return [
        float(1e3 * goal_distances(r.goal, g).mean()) if r.ok else float("nan")
        for r, g in zip(rollouts, goals, strict=True)
    ]


def _point(rollouts: int, distances: list) -> dict:
    values = np.array(distances)
    finite = values[np.isfinite(values)]
    return {
        "rollouts": rollouts,
        "mean_mm": float(finite.mean()) if finite.size else None,
        "median_mm": float(np.median(finite)) if finite.size else None,
        "max_mm": float(finite.max()) if finite.size else None,
        "within_1mm": int((finite <= 1.0).sum()),
        "failed": int((~np.isfinite(values)).sum()),
        "per_goal_mm": [None if not np.isfinite(v) else v for v in distances],
    }


def _train(search, failed, family, pool, train, study, test, out_dir, progress) -> list:
    """Rounds of training until ``budget``, the curve's points on the way (module docstring);
    ``train`` rolls the training policies out, ``pool`` the curve's."""
    curve_path = out_dir / CURVE
    curve = read_json(curve_path) if curve_path.is_file() else []
    first = study.settings.n_initial
    wanted = sorted({first, study.budget} | set(range(study.every, study.budget, study.every)))
    wanted = [n for n in wanted if n >= first]
    while True:
        n = search.asked
        if n in wanted and all(p["rollouts"] != n for p in curve):
            rollouts = pool.map(list(search.policies_for(test)))
            curve.append(_point(n, _distances_mm(rollouts, test)))
            atomic_write_json(curve_path, curve)
            if progress:
                print(f"{n} rollouts: held-out goals {curve[-1]['mean_mm']:.2f} mm mean")
        if n >= study.budget:
            return curve
        # rounds end at multiples of ``batch`` (the first at ``n_initial``), whatever the
        # curve's spacing: the training does not depend on when it is measured
        nxt = min((n // study.batch + 1) * study.batch, study.budget)
        size = nxt - n if n >= first else first - n
        goals = family.draw(search.rng, size)
        policies = search.ask(goals)
        rollouts = train(policies)
        ok = [i for i, r in enumerate(rollouts) if r.ok]
        search.tell(policies[ok], np.array([rollouts[i].goal for i in ok]).reshape(-1, 9))
        failed += len(rollouts) - len(ok)
        save_contextual(out_dir, search, failed)


def _fresh(demo, config, pool, study, test, out_dir, recorded, progress) -> list:
    """The experiment's RWR afresh for each held-out goal, ``per_goal`` rollouts each, the
    searches in lockstep (their rollouts share the pool's batches)."""
    per_goal = study.per_goal
    fresh_config = config.replace(n_initial=min(config.n_initial, per_goal))
    seeds = np.random.SeedSequence(study.seed).spawn(len(test) + 1)[1:]
    rows: dict[int, dict] = {}
    searches, done = {}, {}
    for i, goal in enumerate(test):
        path = out_dir / FRESH_DIR / f"{i:03d}.json"
        key = {"settings": recorded, "goal_m": goal.tolist()}
        if path.is_file():
            stored = read_json(path)
            found = {k: stored.get(k) for k in key} if isinstance(stored, dict) else {}
            if {**found, "settings": _as_run(found.get("settings"))} == key:
                rows[i] = stored
                continue
        searches[i] = RWR(demo, fresh_config, seeds[i], desired_goal=goal)
        done[i] = []
    imitation = None
    while searches:
        batch = [(i, p) for i, s in searches.items() for p in s.ask(per_goal - len(done[i]))]
        is_demo = [np.array_equal(p, demo.policy) for _, p in batch]
        if any(is_demo) and imitation is None:
            imitation = pool.map([demo.policy])[0]
        simulated = iter(pool.map([p for (_, p), d in zip(batch, is_demo, strict=True) if not d]))
        results = [imitation if d else next(simulated) for d in is_demo]
        for i in list(searches):
            mine = [(p, r) for (j, p), r in zip(batch, results, strict=True) if j == i]
            scored = [_rescored(r, test[i], config.delta) for _, r in mine]
            searches[i].tell([p for p, _ in mine], scored)
            done[i] += scored
            if len(done[i]) >= per_goal:
                rows[i] = _fresh_row(done[i], test[i], recorded)
                atomic_write_json(out_dir / FRESH_DIR / f"{i:03d}.json", rows[i])
                del searches[i]
                if progress:
                    print(f"fresh search, goal {i}: {rows[i]['best_mm']:.2f} mm")
    return [rows[i] for i in range(len(test))]


def _rescored(rollout, goal, delta):
    from stiffflop_learning.experiment.studies.new_goals import rescore

    return rescore(rollout, goal, delta)


def _fresh_row(rollouts, goal, recorded) -> dict:
    rewards = np.array([r.reward for r in rollouts])
    best = rollouts[int(np.argmax(rewards))]
    return {
        "settings": recorded,
        "goal_m": goal.tolist(),
        "rollouts": len(rollouts),
        "best_mm": float(1e3 * best.distances.mean()) if best.ok else None,
        "failed": int(sum(not r.ok for r in rollouts)),
    }


def _as_run(recorded):
    """A study.json (or the settings a fresh search's file recorded) written before a setting
    of the policy existed, with that setting's value then (``contextual.SETTINGS_ADDED``):
    such a folder resumes as it ran.  Anything not of that shape is returned as it is."""
    study = recorded.get("study") if isinstance(recorded, dict) else None
    settings = study.get("settings") if isinstance(study, dict) else None
    if not isinstance(settings, dict):
        return recorded
    return {**recorded, "study": {**study, "settings": {**SETTINGS_ADDED, **settings}}}


def _prepare(out_dir: pathlib.Path, recorded: dict, resume: bool) -> None:
    if out_dir.exists() and not out_dir.is_dir():
        raise UserInputError(f"--out {out_dir} exists and is not a folder")
    if out_dir.is_dir() and any(out_dir.iterdir()):
        if not resume:
            raise UserInputError(
                f"--out {out_dir} is not empty; choose a new folder, or pass --resume to go on "
                "from its state"
            )
        stored = read_json(out_dir / STUDY) if (out_dir / STUDY).is_file() else None
        if stored != recorded and _as_run(stored) != recorded:
            raise UserInputError(
                f"--resume: {out_dir} was started with other settings ({out_dir / STUDY}); "
                "run with those, or choose a new folder"
            )
    check_writable(out_dir)


def measure(
    config: ExperimentConfig,
    out_dir,
    study: ContextualStudy | None = None,
    *,
    workers: int = 1,
    resume: bool = False,
    progress: bool = False,
    held_out=None,
) -> dict:
    """Train, trace and compare (module docstring); writes ``out_dir``/report.json, returns it.
    ``held_out``: another study's held_out.json, whose goals are measured instead of drawing
    (they must be ``test_goals`` many)."""
    study = ContextualStudy() if study is None else study
    out_dir = pathlib.Path(out_dir)
    _check_int("--workers", workers, 1)
    recorded = {
        "format": STUDY_FORMAT,
        "version": STUDY_VERSION,
        "study": study.to_json(),
        "config": config.to_json(),
        "held_out_from": None if held_out is None else str(pathlib.Path(held_out).resolve()),
    }
    _prepare(out_dir, recorded, resume)
    atomic_write_json(out_dir / STUDY, recorded)
    config.write(out_dir)
    demo = task.demonstration(config)
    family = GoalFamily(demo.goal, study.radius)
    held_path = out_dir / HELD_OUT  # chosen once: the workspace checks take seconds a goal
    if held_path.is_file():
        held = read_json(held_path)
    elif held_out is not None:  # another study's, so that two settings meet the same goals
        held = _read_held_out(held_out, study)
        atomic_write_json(held_path, held)
    else:
        test, drawn, workspace_mm = _held_out(config, demo, family, study)
        held = {"goals_m": test.tolist(), "drawn": drawn, "workspace_mm": workspace_mm}
        atomic_write_json(held_path, held)
    test, drawn, workspace_mm = np.array(held["goals_m"]), held["drawn"], held["workspace_mm"]
    if (out_dir / STATE).is_file():
        search, failed = load_contextual(out_dir)
    else:
        search, failed = new_search(config, demo, study), 0
    evaluator = make_evaluator(config, demo.goal)
    trainer = make_evaluator(
        config.replace(evaluator=study.train_on or config.evaluator), demo.goal
    )
    if trainer.name == "kinematic":  # in this process, a stack at a time: 10 us a rollout

        def train(policies):
            return evaluate_policies(policies, demo.decoder, trainer)

    with RolloutPool(demo.decoder, evaluator, workers, keep_records=False) as pool:
        if trainer.name != "kinematic":

            def train(policies):
                return pool.map(list(policies))

        curve = _train(search, failed, family, pool, train, study, test, out_dir, progress)
        fresh = (
            _fresh(demo, config, pool, study, test, out_dir, recorded, progress)
            if study.fresh
            else []
        )
    _, failed = load_contextual(out_dir)
    report = {
        **recorded,
        "test_goals_m": test.tolist(),
        "test_goals_drawn": drawn,
        "test_goals_workspace_mm": workspace_mm,
        "curve": curve,
        "training_failed": failed,
        "fresh": [{k: v for k, v in row.items() if k != "settings"} for row in fresh],
        "summary": _summary(curve, fresh, study),
    }
    atomic_write_json(out_dir / REPORT, report)
    return report


def _summary(curve: list, fresh: list, study: ContextualStudy) -> dict:
    last = max(curve, key=lambda p: p["rollouts"])
    out = {
        "training_rollouts": last["rollouts"],
        "zero_rollouts_mean_mm": last["mean_mm"],
        "zero_rollouts_median_mm": last["median_mm"],
        "zero_rollouts_max_mm": last["max_mm"],
        "zero_rollouts_within_1mm": f"{last['within_1mm']}/{study.test_goals}",
    }
    if fresh:
        best = np.array([np.nan if r["best_mm"] is None else r["best_mm"] for r in fresh])
        mine = np.array([np.nan if v is None else v for v in last["per_goal_mm"]])
        out |= {
            "fresh_rollouts_per_goal": study.per_goal,
            "fresh_mean_mm": float(np.nanmean(best)),
            "fresh_within_1mm": f"{int((best <= 1.0).sum())}/{study.test_goals}",
            "contextual_better": f"{int((mine < best).sum())}/{study.test_goals}",
        }
    return out


# ---- command line ------------------------------------------------------------------------------
def add_arguments(parser):
    """Options of ``stiffflop contextual-goals``."""
    d = ContextualStudy()
    s = d.settings
    parser.add_argument("--out", type=pathlib.Path, required=True, help="output folder")
    numbers = [  # option, type, default, what it is (the default is appended)
        ("--budget", int, d.budget, "training rollouts"),
        ("--batch", int, d.batch, "rollouts per round"),
        ("--radius-mm", float, 1e3 * d.radius, "how far the goals move, mm"),
        ("--test-goals", int, d.test_goals, "held-out goals"),
        ("--every", int, d.every, "rollouts between curve points"),
        ("--seed", int, d.seed, "training seed"),
        ("--test-seed", int, d.test_seed, "held-out goals' seed"),
        ("--delta", float, s.delta, "the reward's bandwidth for a goal's samples, 1/m"),
        ("--goal-ridge-mm", float, 1e3 * s.sigma0_goal, "std of the goal-block ridge, mm"),
    ]
    for option, kind, default, what in numbers:
        parser.add_argument(
            option, type=kind, default=default, help=f"{what} (default: {default:g})"
        )
    parser.add_argument(
        "--no-fresh", dest="fresh", action="store_false", help="skip the fresh search per goal"
    )
    parser.add_argument(
        "--all-goals",
        dest="reachable",
        action="store_false",
        help="held-out goals from the whole family, not only those in the arm's static workspace",
    )
    step = s.max_policy_step
    parser.add_argument(
        "--max-policy-step",
        type=_number_or_none,
        default=step,
        help="longest step of a goal's policy from its fit's mean, in std of the fitted "
        f"policies, or 'none' (default: {'none' if step is None else f'{step:g}'})",
    )
    parser.add_argument(
        "--exploration",
        choices=EXPLORATIONS,
        default=s.exploration,
        help="what a training policy is drawn from around its goal's conditional mean: eq. (5)'s "
        "conditional covariance, or the samples' initial spread (better when training on "
        f"kinematics) (default: {s.exploration})",
    )
    parser.add_argument(
        "--evaluator",
        choices=("physics", "kinematic"),
        default="physics",
        help="the measurement's rollouts: the curve and the fresh searches (default: physics)",
    )
    parser.add_argument(
        "--train-on",
        choices=("kinematic", "physics"),
        default=None,
        help="the training's rollouts (default: --evaluator's)",
    )
    parser.add_argument("--workers", type=int, default=1, help="processes (default: 1)")
    parser.add_argument(
        "--held-out",
        type=pathlib.Path,
        default=None,
        metavar="FILE",
        help="measure the goals of another study's held_out.json instead of drawing them",
    )
    parser.add_argument("--resume", action="store_true", help="go on from --out's state")
    parser.add_argument("--quiet", dest="progress", action="store_false", help="no progress lines")
    return parser


def _number_or_none(text: str) -> float | None:
    """An option's number, or None for 'none'."""
    if text.strip().lower() == "none":
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number or 'none'") from None


def main(args) -> int:
    """Run from parsed arguments; UserInputError for bad options (one line, exit 2)."""
    try:
        settings = ContextualSettings(
            delta=args.delta,
            sigma0_goal=1e-3 * args.goal_ridge_mm,
            max_policy_step=args.max_policy_step,
            exploration=args.exploration,
        )
    except ValueError as error:
        raise UserInputError(str(error)) from None
    study = ContextualStudy(
        budget=args.budget,
        batch=args.batch,
        radius=1e-3 * args.radius_mm,
        test_goals=args.test_goals,
        every=args.every,
        fresh=args.fresh,
        reachable=args.reachable,
        train_on=args.train_on,
        seed=args.seed,
        test_seed=args.test_seed,
        settings=settings,
    )
    stored = read_config(args.out) if args.resume and args.out.is_dir() else None
    if stored is not None and stored.evaluator != args.evaluator:  # not the stored one, silently
        raise UserInputError(
            f"--resume: {args.out} was measured with --evaluator {stored.evaluator}; pass "
            f"--evaluator {stored.evaluator} (got {args.evaluator})"
        )
    config = stored if stored is not None else ExperimentConfig(evaluator=args.evaluator)
    try:
        report = measure(
            config,
            args.out,
            study,
            workers=args.workers,
            resume=args.resume,
            progress=args.progress,
            held_out=args.held_out,
        )
    except KeyboardInterrupt:
        print(
            f"interrupted; the training state is in {args.out / STATE}: run the same command "
            "with --resume to go on",
            file=sys.stderr,
        )
        return 130
    print(
        ", ".join(
            f"{k} {v:.2f}" if isinstance(v, float) else f"{k} {v}"
            for k, v in report["summary"].items()
        )
    )
    return 0


if __name__ == "__main__":
    from stiffflop_learning.experiment.studies.new_goals import run_as_script

    run_as_script(add_arguments, main, __doc__)

"""``stiffflop reproduce``: the paper's octopus experiment, imitation then self-refinement.

Malekzadeh, Calinon et al. 2014, "Imitation of octopus motion by the STIFF-FLOP robot":
the octopus reach is encoded by DS-GMR (``learning.pipeline``), retargeted to the two-module
robot, and refined by reward-weighted regression (``learning.rwr``, eq. 5) on rollouts of the
robot (``stiffflop_sim.evaluate``: MuJoCo physics by default, or the paper's CC kinematics).

Search (``method="rwr"``), the paper's settings and the ones it leaves open
--------------------------------------------------------------------------
- policy: theta (36,), the GMM centres and first eigencomponents (3 Gaussians in 6-D);
  goal: the robot tip at t = 0.2, 0.5, 1 (9-D); desired goal: the octopus tip there;
  reward r = 1/3 sum exp(-delta |x_r - x_o|), delta = 100 /m (``evaluate.DELTA``).
- natural scale of each policy dimension: the std of the GMM data xi = [t, s, y] along it
  (``Demonstration.natural_scale``: 0.29 for t and s, 3.1-4.3 for the scaled surface channels).
- start: ``N_INITIAL`` = 20 initial rollouts, the paper's "20 randomly generated policies based
  on the initial demonstration": rollout 0 is the demonstration's own policy (imitation only),
  rollouts 1-19 are drawn from N(theta_demo, (INITIAL_SPREAD * scale)^2); then one new
  rollout per iteration, drawn from the conditional Gaussian given the desired goal.
- Sigma0 = (SIGMA0 * scale)^2 per dimension, the minimal exploration noise of eq. (5).
- M = ``N_BEST`` = 30 best samples kept (PbDlib keeps 5; ``learning.rwr`` shows a 9-D goal
  needs M well above 9; on this task M = 10 never improved on the initial batch in 4/4 physics
  runs, M = 18 stalled in 1-2 of 5 kinematic runs, M = 30 in 0-1).
- a failed rollout (unstable physics) gets reward 0 and is told with the goal it aimed at.

Octopus-to-robot scaling: the octopus arm is rescaled to ``octopus.ROBOT_LENGTH`` = 0.118 m at
t = 0, the middle of the lengths (about 0.113-0.124 m) for which all three goal tips lie in the
pressure-feasible static workspace (``stiffflop_sim.workspace``, ``scripts/goal_workspace.py``).
At the earlier 0.11 m the curled t = 0.2 pose (33 mm along the rest axis, 85 mm to the side) was
1.9 mm outside it, and the 30-run mean final tip distance was 7.3 mm; at 0.118 m, same search,
1.6 mm over 4 runs and 2.5 mm over 8.

What limited the physics result was the controller, not the search.  The imitation asks for
41 pressure-infeasible module targets (21 of module 1 at t <= 0.4, the curled start, and 20 of
module 2 at t = 0.62-1).  The controller first moved
each offending module alone to its nearest feasible target (``CCController(feasibility=
"module")``), which shifted the tip by up to 11.5 mm: the physics tip at t = 0.2 missed the
octopus by 14.5 mm where the CC kinematics of the same trajectory miss by 5.8 mm.  The goal map
the search saw was flat along saturated chambers and kinked where they saturate, the linear
goal-to-policy regression extrapolated far beyond the initial policies, and some runs stalled
(30 runs, 80 iterations: mean final tip distance 2.23 mm, 18 of 30 runs within 20 iterations).
The controller now moves all modules of such a sample jointly to the feasible shape whose tip is
nearest the requested tip (``feasibility="tip"``, the default): the physics imitation starts at
5.0, 6.3, 3.4 mm (kinematics 5.8, 6.2, 3.6 mm) and the search sees nearly the kinematic
landscape: over 30 runs of 80 iterations the mean final tip distance is 0.26 mm (kinematic
rollouts: 0.30 mm), and the worst run ends at 1.2 mm.

How the defaults were chosen (physics, tip projection, 16 runs, seed 0, 40 iterations; mean over
runs of the final mean tip distance over the three time points; runs reaching 90 % of their
final reward within 20 iterations): spread/Sigma0 0.05/0.01 (the earlier default) 0.71 mm,
13/16 (0.41 mm, 12/16 after 80 iterations); 0.03/0.005 (the default) 0.59 mm, 14/16;
0.03/0.002 0.55 mm, 13/16; 0.03/0.005 with M = 20 0.98 mm, 5 runs stalled.  In all of them the
same two runs (runs 3 and 12 of seed 0) are still at 1.5-3 mm after 40 iterations (0.87 and
0.95 mm after 80, with the default).  What is left slow: 7 of 30 runs are at 1.6-3.8 mm after
iteration 20 and keep improving (to 0.1-1.2 mm), so they reach 90 % of their 80-iteration reward
later than iteration 20, though the mean reward curve does so at iteration 9.

Before the tip projection (8 runs, 0.05/0.01 2.6 mm): 0.05/0.02 3.0 mm; 0.05/0.005 2.6 mm;
0.1/0.01 3.4 mm; M = 20 2.7 mm; delta 200 /m 2.8 mm; a goal-step trust region
(``RWRSearch(max_step=...)``) of 2 std 5.6 mm, of 4 std 2.6 mm.

Baseline (``method="cma"``): CMA-ES (Hansen's ``cma``) on the same theta in normalised
coordinates z = (theta - theta_demo) / scale, x0 = 0, sigma0 = INITIAL_SPREAD (so its initial
spread matches RWR's), minimising 1 - r, same decoding and limits, same budget of
20 + iterations rollouts (rollout 0 is the demonstration, recorded but not told to CMA; the last
generation is cut at the budget).  ``method="both"`` runs
both from the same seeds and also writes ``sample_efficiency.png``.

Runs are independent: run i of every method uses ``SeedSequence(seed).spawn(runs)[i]``; all
random numbers are drawn here, never in the workers, and all runs advance in lockstep so one
batch of rollouts (20 per run at the start, then one per run) is spread over the workers.

Outputs in ``out_dir``: report.json, convergence.png, tips.png, policy.npz (keys t, cc as
``simulate.save_trajectory`` plus policy, goal, achieved_goal), reach.mp4 and reach_run/ (the
replay it renders, re-renderable with ``stiffflop render``; unless video=False),
sample_efficiency.png (method="both"), and checkpoints/ (options.json plus one pickle per run,
written atomically after every iteration; ``resume=True`` continues from them bit-identically).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import pickle
import time

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is first imported (headless video)

import numpy as np  # noqa: E402

from learning import pipeline, rwr  # noqa: E402
from learning.rwr import RWRSearch  # noqa: E402

from . import evaluate  # noqa: E402
from . import reproduce_outputs as outputs  # noqa: E402
from .atomic import atomic_write  # noqa: E402

__all__ = [
    "DEFAULT_ITERATIONS",
    "INITIAL_SPREAD",
    "METHODS",
    "N_INITIAL",
    "SIGMA0",
    "add_arguments",
    "main",
    "reproduce",
]

# The paper converges after 10-20 iterations (kinematic rollouts).  On physics rollouts the reward
# still rises after 40: over 30 seeded runs the mean final tip distance is 0.59 mm at 40
# iterations and 0.26 mm at 80.
DEFAULT_ITERATIONS = 80
N_INITIAL = 20  # paper: 20 random initial policies
INITIAL_SPREAD = 0.03  # std of the initial policies, in units of each dimension's natural scale
SIGMA0 = 0.005  # minimal exploration std, same units
N_BEST = 30  # M, best samples kept by the importance sampling of eq. (5)
METHODS = ("rwr", "cma", "both")
EVALUATORS = ("physics", "kinematic")
CHECKPOINT_DIR = "checkpoints"


# ---- one run of one method ----------------------------------------------------------
class _Book:
    """Every rollout of a run, in order: policies (n, P), goals (n, 9), rewards (n,),
    distances (n, 3) m (NaN for failed rollouts), ok (n,), failures [(index, message)]."""

    def __init__(self, policy_dim: int):
        self.policies = np.empty((0, policy_dim))
        self.goals = np.empty((0, 9))
        self.rewards = np.empty(0)
        self.distances = np.empty((0, 3))
        self.ok = np.empty(0, dtype=bool)
        self.failures: list[tuple[int, str]] = []

    @property
    def n(self) -> int:
        return self.rewards.size

    def add(self, policy, rollout: evaluate.Rollout) -> None:
        if not rollout.ok:
            self.failures.append((self.n, rollout.message))
        self.policies = np.vstack([self.policies, policy])
        self.goals = np.vstack([self.goals, rollout.goal])
        self.rewards = np.append(self.rewards, rollout.reward)
        self.distances = np.vstack([self.distances, rollout.distances])
        self.ok = np.append(self.ok, rollout.ok)


class _RWRRun:
    method = "rwr"

    def __init__(self, demo: pipeline.Demonstration, seed: np.random.SeedSequence):
        self.book = _Book(demo.policy.size)
        self.demo_policy = demo.policy.copy()
        self.search = RWRSearch(
            desired_goal=demo.goal,
            sigma0_policy=SIGMA0 * demo.natural_scale,
            n_best=N_BEST,
            initial_policy=demo.policy,
            initial_sigma=INITIAL_SPREAD * demo.natural_scale,
            n_initial=N_INITIAL,
            seed=seed,
        )

    def propose(self, remaining: int) -> list[np.ndarray]:
        if self.book.n == 0:  # rollout 0: the demonstration; then the random initial policies
            n_random = min(N_INITIAL, remaining) - 1
            return [self.demo_policy] + [self.search.ask() for _ in range(n_random)]
        n_new = max(1, N_INITIAL - self.search.n_samples)  # rest of the initial batch, then one
        return [self.search.ask() for _ in range(min(n_new, remaining))]

    def accept(self, policies, rollouts, fallback_goal: np.ndarray) -> None:
        for policy, rollout in zip(policies, rollouts, strict=True):
            goal = rollout.goal if np.all(np.isfinite(rollout.goal)) else fallback_goal
            self.search.tell(policy, goal, rollout.reward)
            self.book.add(policy, rollout)

    def state(self) -> dict:
        return {"search": self.search.state_dict()}

    def load(self, state: dict) -> None:
        self.search = RWRSearch.from_state_dict(state["search"])


class _NormalSource:
    """randn(lam, N) for cma from a numpy Generator (picklable, never the global RNG)."""

    def __init__(self, rng: np.random.Generator):
        self.rng = rng

    def __call__(self, *shape):
        return self.rng.standard_normal(shape)


class _CMARun:
    method = "cma"

    def __init__(self, demo: pipeline.Demonstration, seed: np.random.SeedSequence):
        import cma

        self.book = _Book(demo.policy.size)
        self.centre, self.scale = demo.policy.copy(), demo.natural_scale.copy()
        options = {
            "randn": _NormalSource(np.random.default_rng(seed)),
            "seed": np.nan,  # cma: leave numpy's global RNG alone
            "verbose": -9,
            "verb_disp": 0,
            "verb_log": 0,
        }
        self.es = cma.CMAEvolutionStrategy(np.zeros(demo.policy.size), INITIAL_SPREAD, options)
        self.pending: list[np.ndarray] = []  # the current generation, in z
        self.pending_f: list[float] = []  # 1 - r of its evaluated members

    def propose(self, remaining: int) -> list[np.ndarray]:
        first = [self.centre.copy()] if self.book.n == 0 else []  # rollout 0: the demonstration
        remaining -= len(first)
        if remaining <= 0:
            return first
        if not self.pending:
            self.pending = [np.asarray(z, dtype=float) for z in self.es.ask()]
            self.pending_f = []
        start = len(self.pending_f)
        chosen = self.pending[start : start + min(remaining, len(self.pending) - start)]
        return first + [self.centre + z * self.scale for z in chosen]

    def accept(self, policies, rollouts, fallback_goal: np.ndarray) -> None:
        pairs = list(zip(policies, rollouts, strict=True))
        if self.book.n == 0:  # the demonstration: recorded, not part of a CMA generation
            self.book.add(*pairs.pop(0))
        for policy, rollout in pairs:
            self.pending_f.append(1.0 - rollout.reward)  # CMA minimises 1 - r
            self.book.add(policy, rollout)
        if self.pending and len(self.pending_f) == len(self.pending):
            self.es.tell(self.pending, self.pending_f)
            self.pending, self.pending_f = [], []

    def state(self) -> dict:
        return {"es": pickle.dumps(self.es), "pending": self.pending, "pending_f": self.pending_f}

    def load(self, state: dict) -> None:
        self.es = pickle.loads(state["es"])
        self.pending = list(state["pending"])
        self.pending_f = list(state["pending_f"])


_RUN_CLASSES = {"rwr": _RWRRun, "cma": _CMARun}


# ---- checkpoints --------------------------------------------------------------------
def _atomic_write_bytes(path: pathlib.Path, payload: bytes) -> None:
    atomic_write(path, lambda tmp: pathlib.Path(tmp).write_bytes(payload))


def _checkpoint_path(out_dir: pathlib.Path, method: str, index: int) -> pathlib.Path:
    return out_dir / CHECKPOINT_DIR / f"{method}_run{index:03d}.pkl"


def _save_checkpoint(out_dir: pathlib.Path, method: str, index: int, run) -> None:
    book = run.book
    payload = {
        "method": method,
        "run": index,
        "book": {
            "policies": book.policies,
            "goals": book.goals,
            "rewards": book.rewards,
            "distances": book.distances,
            "ok": book.ok,
            "failures": book.failures,
        },
        **run.state(),
    }
    _atomic_write_bytes(_checkpoint_path(out_dir, method, index), pickle.dumps(payload))


def _load_checkpoint(out_dir: pathlib.Path, method: str, index: int, run) -> bool:
    path = _checkpoint_path(out_dir, method, index)
    if not path.is_file():
        return False
    with open(path, "rb") as handle:
        payload = pickle.load(handle)
    run.load(payload)
    for key, value in payload["book"].items():
        setattr(run.book, key, value)
    return True


def _settings(evaluator: evaluate._Evaluator) -> dict:
    return {
        "n_initial": N_INITIAL,
        "initial_spread": INITIAL_SPREAD,
        "sigma0": SIGMA0,
        "n_best": N_BEST,
        "rwr_backtrack": rwr.DEFAULT_BACKTRACK,
        "rwr_recovery": rwr.DEFAULT_RECOVERY,
        "robot_length_m": pipeline.ROBOT_LENGTH,
        "dsgmr_kp": pipeline.KP,
        "channel_std": pipeline.CHANNEL_STD,
        "n_components": pipeline.N_COMPONENTS,
        **evaluator.settings(),
    }


def _check_resume(stored: dict, current: dict) -> None:
    for key in ("runs", "seed", "method", "evaluator", "settings"):
        if stored.get(key) != current[key]:
            raise ValueError(
                f"resume: {key}={current[key]!r} differs from the checkpoint's "
                f"{key}={stored.get(key)!r}; resume with the same runs, seed, method and "
                "evaluator (iterations and workers may change)"
            )


# ---- validation ---------------------------------------------------------------------
def _check_int(name: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{name}={value!r}; must be an integer >= {low}")
    return int(value)


def _prepare_out_dir(out_dir: pathlib.Path, resume: bool) -> None:
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"output path {out_dir} exists and is not a folder")
    if out_dir.is_dir() and any(out_dir.iterdir()) and not resume:
        raise ValueError(
            f"output folder {out_dir} is not empty; choose a new folder, empty it, or pass "
            "resume=True (--resume) to continue its checkpoints"
        )
    try:
        (out_dir / CHECKPOINT_DIR).mkdir(parents=True, exist_ok=True)
        probe = out_dir / CHECKPOINT_DIR / f".write-test{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as error:
        raise ValueError(f"output folder {out_dir} is not writable ({error})") from error


# ---- the experiment -----------------------------------------------------------------
def _search(method, demo, pool, options, out_dir, budget, fallback_goal, progress):
    """Run every run of one method to ``budget`` rollouts; returns (runs, rollouts done now)."""
    from tqdm import tqdm

    seeds = np.random.SeedSequence(options["seed"]).spawn(options["runs"])
    runs = []
    for index, seed in enumerate(seeds):
        run = _RUN_CLASSES[method](demo, seed)
        _load_checkpoint(out_dir, method, index, run)
        if run.book.n > budget:
            raise ValueError(
                f"iterations={budget - N_INITIAL} is fewer than the "
                f"{run.book.n - N_INITIAL} iterations already in the checkpoint of {method} "
                f"run {index}; allowed: iterations >= {run.book.n - N_INITIAL}"
            )
        runs.append(run)
    done = sum(run.book.n for run in runs)
    n_new = 0
    bar = tqdm(
        total=budget * len(runs),
        initial=done,
        unit="rollout",
        desc=f"{method} search",
        disable=not progress,
        leave=False,
    )
    while True:
        active = [run for run in runs if run.book.n < budget]
        if not active:
            break
        proposals = [run.propose(budget - run.book.n) for run in active]
        rollouts = pool.map([p for batch in proposals for p in batch])
        start = 0
        for run, batch in zip(active, proposals, strict=True):
            run.accept(batch, rollouts[start : start + len(batch)], fallback_goal)
            start += len(batch)
        for run in active:
            _save_checkpoint(out_dir, method, runs.index(run), run)
        bar.update(len(rollouts))
        n_new += len(rollouts)
    bar.close()
    return runs, n_new


def reproduce(
    out_dir,
    *,
    runs: int = 1,
    iterations: int | None = None,
    seed: int = 0,
    workers: int | None = None,
    method: str = "rwr",
    evaluator: str = "physics",
    resume: bool = False,
    video: bool = True,
    progress: bool = True,
) -> dict:
    """Imitation + self-refinement of the octopus reach; writes the outputs, returns the report.

    ``iterations`` defaults to DEFAULT_ITERATIONS (80) after the 20 initial rollouts;
    ``workers`` to os.cpu_count().  See the module docstring for everything else.
    """
    runs = _check_int("runs", runs, 1)
    iterations = (
        DEFAULT_ITERATIONS if iterations is None else _check_int("iterations", iterations, 0)
    )
    seed = _check_int("seed", seed, 0)
    workers = (os.cpu_count() or 1) if workers is None else _check_int("workers", workers, 1)
    if method not in METHODS:
        raise ValueError(f"method={method!r}; allowed: {', '.join(map(repr, METHODS))}")
    if evaluator not in EVALUATORS:
        raise ValueError(f"evaluator={evaluator!r}; allowed: {', '.join(map(repr, EVALUATORS))}")
    out_dir = pathlib.Path(out_dir)
    _prepare_out_dir(out_dir, resume)

    wall = time.perf_counter()
    demo = pipeline.default_demonstration()
    rollout_evaluator = evaluate.make_evaluator(evaluator, demo.goal)
    options = {
        "runs": runs,
        "seed": seed,
        "method": method,
        "evaluator": evaluator,
        "settings": _settings(rollout_evaluator),
    }
    options_path = out_dir / CHECKPOINT_DIR / "options.json"
    if options_path.is_file():
        if not resume:  # unreachable (non-empty folder), kept as a guard
            raise ValueError(f"{out_dir} holds checkpoints; pass resume=True")
        _check_resume(json.loads(options_path.read_text()), options)
    else:
        _atomic_write_bytes(options_path, (json.dumps(options, indent=2) + "\n").encode())

    methods = ("rwr", "cma") if method == "both" else (method,)
    budget = N_INITIAL + iterations
    n_rollouts = 0
    with evaluate.RolloutPool(demo.decoder, rollout_evaluator, workers) as pool:
        imitation = pool.map([demo.policy])[0]  # the imitation-only policy, not told to searches
        fallback_goal = imitation.goal if np.all(np.isfinite(imitation.goal)) else demo.goal
        results, timing = {}, {}
        for name in methods:
            started = time.perf_counter()
            results[name], n_new = _search(
                name, demo, pool, options, out_dir, budget, fallback_goal, progress
            )
            seconds = time.perf_counter() - started
            timing[name] = {
                "wall_time_s": seconds,
                "rollouts": n_new,
                "rollouts_per_second": n_new / seconds if seconds > 0 else None,
            }
            n_rollouts += n_new
    search_wall = time.perf_counter() - wall

    primary = results[methods[0]]
    best_run = max(range(runs), key=lambda i: primary[i].book.rewards.max())
    best_index = int(np.argmax(primary[best_run].book.rewards))
    best_policy = primary[best_run].book.policies[best_index]
    best_cc = pipeline.policy_to_cc(best_policy, demo)
    refined = rollout_evaluator.evaluate(best_cc, demo.t)  # again, for its tip path
    retargeted = rollout_evaluator.evaluate(demo.cc_retargeted, demo.t)  # no DS-GMR
    report = outputs.build_report(
        options=options,
        iterations=iterations,
        workers=workers,
        demo=demo,
        imitation=imitation,
        retargeted=retargeted,
        results=results,
        n_initial=N_INITIAL,
        wall_time_s=search_wall,
        n_rollouts=n_rollouts,
        best={"method": methods[0], "run": best_run, "rollout": best_index},
    )
    report["timing"] = timing  # per method, this invocation only
    outputs.write_policy(out_dir / "policy.npz", demo, best_policy, best_cc, refined)
    outputs.plot_convergence(out_dir / "convergence.png", report)
    outputs.plot_tips(out_dir / "tips.png", demo, imitation, refined, evaluator)
    if method == "both":
        outputs.plot_sample_efficiency(out_dir / "sample_efficiency.png", report)
    if video:
        outputs.write_video(out_dir / "reach.mp4", demo, best_cc, progress=progress)
    report["total_wall_time_s"] = time.perf_counter() - wall
    outputs.write_report(out_dir / "report.json", report)
    return report


# ---- command line -------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Options of ``stiffflop reproduce``."""
    parser.add_argument(
        "--out", type=pathlib.Path, required=True, help="output folder (new or empty)"
    )
    parser.add_argument("--runs", type=int, default=1, help="independent seeded runs (default 1)")
    parser.add_argument(
        "--iterations",
        type=int,
        default=None,
        help=f"self-refinement iterations after the {N_INITIAL} initial rollouts "
        f"(default {DEFAULT_ITERATIONS})",
    )
    parser.add_argument("--seed", type=int, default=0, help="master seed (default 0)")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    parser.add_argument("--method", choices=METHODS, default="rwr", help="search (default rwr)")
    parser.add_argument(
        "--evaluator", choices=EVALUATORS, default="physics", help="rollouts (default physics)"
    )
    parser.add_argument("--resume", action="store_true", help="continue the checkpoints in --out")
    parser.add_argument("--no-video", dest="video", action="store_false", help="skip reach.mp4")
    parser.add_argument("--quiet", dest="progress", action="store_false", help="no progress bars")
    return parser


def main(args: argparse.Namespace) -> int:
    """Run ``reproduce`` from parsed arguments (``stiffflop reproduce``).

    User errors raise ValueError, which ``stiffflop_sim.cli`` turns into one line on stderr.
    """
    report = reproduce(
        args.out,
        runs=args.runs,
        iterations=args.iterations,
        seed=args.seed,
        workers=args.workers,
        method=args.method,
        evaluator=args.evaluator,
        resume=args.resume,
        video=args.video,
        progress=args.progress,
    )
    print(outputs.summary_text(report))
    return 0

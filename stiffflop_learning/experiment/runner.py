"""``stiffflop reproduce``: the paper's octopus experiment, imitation then self-refinement.

Malekzadeh, Calinon et al. 2014, "Imitation of octopus motion by the STIFF-FLOP robot": the octopus
reach is encoded by DS-GMR (``stiffflop_learning.pipeline``), retargeted to the robot's modules, and
refined by reward-weighted regression (eq. 5; ``search.RWR``) on rollouts of the robot
(``evaluators``: MuJoCo physics by default, or the paper's CC kinematics); ``method="cma"`` runs the
CMA-ES baseline on the same budget, ``"both"`` runs both from the same seeds. Every setting is in
``ExperimentConfig``; the figures and how the defaults were chosen are in ``docs/experiment.md``.

Runs are independent: run i of every method draws from ``SeedSequence(seed).spawn(runs)[i]``;
every random number is drawn in this process, never in the workers.  The runs advance
concurrently (``schedule.advance``): a run asks for its next batch (n_initial policies at the
start, then one) as soon as its last one is back, so the workers always have rollouts queued;
the imitation rollout is simulated once and stands for rollout 0 of every run (it is
deterministic).  Each run's checkpoint is written (atomically) after its first batch, then
every ``schedule.CHECKPOINT_EVERY_S`` at most and at the end, so an interrupt loses at most
that much work, and ``ReproduceOptions(resume=True)`` continues bit-identically.  Rollouts
run in worker processes (``pool.RolloutPool``) or as Ray tasks (``backend="ray"``,
``ray_backend``), or each whole run is one Ray task (``ray_tasks="runs"``, ``ray_runs``: the
driver writes the snapshots it streams back); workers send back slim rollouts, and the one
physics record the outputs need (the best rollout's, for the video) is simulated again here,
with the same numbers.

This process's own costs compete with the workers for the cores: its rollouts are slim too,
and the workers start before them (``RolloutPool.start``).  The report's two fixed figures
(``task.reproduction_error``, ``task.goal_workspace``) are computed after the search, in this
thread: computed in a thread beside the search they were 4-5 s cheaper in wall time, but their
last bits then depended on the BLAS thread count that thread happened to see (a process-wide
setting the main thread's ``threadpool_limits`` also changes), so the report was not
bit-identical from run to run.

Outputs in ``out_dir``: config.json, report.json, convergence.png, tips.png, policy.npz,
reach.mp4 with reach_run/ (the rollout it renders; unless ``video`` is None),
sample_efficiency.png (method="both"), and checkpoints/ (one JSON file per run).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import pathlib
import shutil
import signal
import threading
import time

from threadpoolctl import threadpool_limits

from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import (
    CONFIG_FILE,
    ExperimentConfig,
    read_config,
    read_json,
)
from stiffflop_learning.experiment.outputs import figures
from stiffflop_learning.experiment.outputs import report as reporting
from stiffflop_learning.experiment.rollouts.evaluators import (
    PhysicsEvaluator,
    evaluate_policy,
    make_evaluator,
)
from stiffflop_learning.experiment.rollouts.pool import RolloutPool
from stiffflop_learning.experiment.search import schedule
from stiffflop_learning.experiment.search.history import CHECKPOINT_DIR
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.output import check_writable
from stiffflop_sim.video.options import DEFAULT_VIDEO, VideoOptions

__all__ = ["BACKENDS", "RAY_TASKS", "ExperimentInterrupted", "ReproduceOptions", "reproduce"]

BACKENDS = ("process", "ray")  # where rollouts run: worker processes, or Ray tasks
RAY_TASKS = ("rollouts", "runs")  # what one Ray task is: a rollout, or a whole run


class ExperimentInterrupted(Exception):
    """Ctrl-C or SIGTERM stopped the experiment; its checkpoints hold ``rollouts`` rollouts."""

    def __init__(self, rollouts: int, signum: int):
        name = signal.Signals(signum).name
        super().__init__(f"interrupted ({name}) after {rollouts} rollouts; continue with --resume")
        self.rollouts, self.signum = rollouts, signum


class _Signal(KeyboardInterrupt):
    """Raised in the main thread by the SIGINT/SIGTERM handlers below."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


@contextlib.contextmanager
def _signals_raise(received: list):
    """SIGINT and SIGTERM raise ``_Signal`` in the main thread (a no-op in other threads), and
    are appended to ``received``: a wait in Ray's C++ core that the handler interrupts raises
    a plain ``KeyboardInterrupt`` in its place, and ``received`` still names the signal."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        received.append(signum)
        raise _Signal(signum)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


# what an experiment writes into its folder, and so what --force deletes (nothing else)
OUTPUTS = (
    CONFIG_FILE,
    "report.json",
    "convergence.png",
    "tips.png",
    "sample_efficiency.png",
    "policy.npz",
    "reach.mp4",
)


def make_pool(backend, session, demo, evaluator, workers: int, ray_tasks: str = "rollouts"):
    """The rollout pool of ``backend``; its rollouts carry no physics record (the faster
    path, same numbers: ``pool`` module docstring).  With ``ray_tasks="runs"``: the Ray
    scheduler of whole runs (``ray_runs.RayRuns``)."""
    if backend == "ray" and ray_tasks == "runs":
        from stiffflop_learning.experiment.search.ray_runs import RayRuns  # Ray only when asked for

        return RayRuns(demo, evaluator, session)
    if backend == "ray":
        from stiffflop_learning.experiment.rollouts.ray_backend import RayPool

        return RayPool(demo.decoder, evaluator, session, keep_records=False)
    return RolloutPool(demo.decoder, evaluator, workers, keep_records=False)


def _holds_files(out_dir: pathlib.Path) -> bool:
    """Whether ``out_dir`` holds anything but an empty checkpoints folder (what a run that
    stopped before its first output leaves: the same command can then run again)."""
    if not out_dir.is_dir():
        return False
    checkpoints = out_dir / CHECKPOINT_DIR
    return any(p != checkpoints for p in out_dir.iterdir()) or (
        checkpoints.is_dir() and any(checkpoints.iterdir())
    )


def _prepare_out_dir(out_dir: pathlib.Path, resume: bool, force: bool) -> None:
    """Refuse an output folder that cannot take this run (``ReproduceOptions`` has refused
    resume and force together); with ``force``, delete an earlier experiment's files first."""
    if out_dir.exists() and not out_dir.is_dir():
        raise UserInputError(f"--out {out_dir} exists and is not a folder")
    if force and out_dir.is_dir():
        for name in OUTPUTS:
            (out_dir / name).unlink(missing_ok=True)
        for name in (CHECKPOINT_DIR, "reach_run"):
            shutil.rmtree(out_dir / name, ignore_errors=True)
    if _holds_files(out_dir) and not resume:
        if force:
            others = sorted(path.name for path in out_dir.iterdir())
            raise UserInputError(
                f"--out {out_dir} also holds {', '.join(others[:5])}, which --force does not "
                "delete (only an experiment's own files); choose a new folder"
            )
        raise UserInputError(
            f"--out {out_dir} is not empty; choose a new folder, pass --resume to continue its "
            "checkpoints, or --force to start afresh"
        )
    check_writable(out_dir)


def _finished_report(out_dir: pathlib.Path, config: ExperimentConfig, video: bool) -> dict | None:
    """The report of ``out_dir`` if it holds this experiment finished, with every output asked
    for (then a resume has nothing to do: it rewrites nothing and adds no time); else None.
    The report is returned with ``"finished_before": True`` (not written)."""
    path = out_dir / "report.json"
    if not path.is_file():
        return None
    report = read_json(path)
    stored = report.get("config") if isinstance(report, dict) else None
    try:
        same = ExperimentConfig.from_json(stored, str(path)) == config
    except (UserInputError, TypeError):  # a report of another version: make it anew
        return None
    wanted = ["policy.npz", "convergence.png", "tips.png"]
    wanted += ["sample_efficiency.png"] if config.method == "both" else []
    wanted += ["reach.mp4"] if video else []
    if not same or not all((out_dir / name).is_file() for name in wanted):
        return None
    return {**report, "finished_before": True}


TIMING_FILE = "timing.json"  # in the checkpoints: wall time and rollouts over every invocation


def _add_timing(out_dir: pathlib.Path, seconds: float, rollouts: int) -> dict:
    """Add one invocation's search time and rollouts to the folder's totals; return them."""
    from stiffflop_sim.atomic import atomic_write_json

    path = out_dir / CHECKPOINT_DIR / TIMING_FILE
    totals = read_json(path) if path.is_file() else {"wall_time_s": 0.0, "rollouts": 0}
    totals = {
        "wall_time_s": float(totals["wall_time_s"]) + seconds,
        "rollouts": int(totals["rollouts"]) + rollouts,
    }
    atomic_write_json(path, totals)
    return totals


@dataclasses.dataclass(frozen=True, kw_only=True)
class ReproduceOptions:
    """How ``reproduce`` runs an experiment, as opposed to what it runs (``ExperimentConfig``):
    none of these is in config.json, and each may change on resume.  Checked when made (one
    ``UserInputError`` line each, naming the command line's option).

    Fields (keyword-only)
    ---------------------
    workers : processes, or the CPUs of a local Ray (default None: os.cpu_count(); with an
        ``address``, the cluster's CPUs).
    resume : continue the checkpoints in the output folder.
    force : delete an earlier experiment's files there first (``OUTPUTS``, checkpoints).
    video : the options of reach.mp4, or None for no video (default: ``DEFAULT_VIDEO``).
    progress : show progress bars.
    backend : where rollouts run (``BACKENDS``): worker processes, or Ray tasks.
    address : with backend "ray": the cluster's head node (default None: a local Ray).
    ray_tasks : with backend "ray": what one Ray task is (``RAY_TASKS``), a rollout or a run.
    """

    workers: int | None = None
    resume: bool = False
    force: bool = False
    video: VideoOptions | None = DEFAULT_VIDEO
    progress: bool = True
    backend: str = "process"
    address: str | None = None
    ray_tasks: str = "rollouts"

    def __post_init__(self) -> None:
        workers, backend, ray_tasks = self.workers, self.backend, self.ray_tasks
        if workers is not None and (
            isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
        ):
            raise UserInputError(f"--workers {workers!r}; must be an integer >= 1")
        if backend not in BACKENDS:
            raise UserInputError(f"--backend {backend!r}; allowed: {', '.join(BACKENDS)}")
        if ray_tasks not in RAY_TASKS:
            raise UserInputError(f"--ray-tasks {ray_tasks!r}; allowed: {', '.join(RAY_TASKS)}")
        if ray_tasks != "rollouts" and backend != "ray":
            raise UserInputError(f"--ray-tasks {ray_tasks} schedules Ray tasks: add --backend ray")
        if self.address is not None and backend != "ray":
            raise UserInputError(
                f"--address {self.address} is the address of a Ray cluster: add --backend ray"
            )
        if self.resume and self.force:
            raise UserInputError(
                "--resume continues a folder and --force starts it afresh: pick one"
            )
        if self.video is not None and not isinstance(self.video, VideoOptions):
            raise UserInputError(
                f"video={self.video!r}; allowed: a VideoOptions, or None for no video"
            )


def reproduce(config: ExperimentConfig, out_dir, options: ReproduceOptions | None = None) -> dict:
    """Imitation + self-refinement of the octopus reach; writes the outputs, returns the report.

    ``config`` is what runs (stored in ``out_dir``/config.json, compared on resume), ``options``
    how (default ``ReproduceOptions()``: all cores, a video, progress bars, worker processes).
    Raises ``UserInputError`` for bad options or folders and ``ExperimentInterrupted`` after
    Ctrl-C or SIGTERM (its checkpoints are kept).
    """
    from tqdm import tqdm

    if not isinstance(config, ExperimentConfig):
        raise TypeError(
            f"reproduce(config, out_dir, options): config must be an ExperimentConfig; got "
            f"{type(config).__name__}"
        )
    options = ReproduceOptions() if options is None else options
    workers, backend, address = options.workers, options.backend, options.address
    ray_tasks, progress = options.ray_tasks, options.progress
    if backend == "ray":  # ray installed, the cluster answers: before anything is written
        from stiffflop_learning.experiment.rollouts.ray_backend import check_address

        check_address(address)
    out_dir = pathlib.Path(out_dir)
    _prepare_out_dir(out_dir, options.resume, options.force)
    stored = read_config(out_dir)
    if stored is not None:
        config = config.settled_for(stored)
        config.check_resume(stored)
        finished = _finished_report(out_dir, config, options.video is not None)
        if finished is not None:
            return finished

    wall = time.perf_counter()
    demo = task.demonstration(config)
    evaluator = make_evaluator(config, demo.goal).with_records(False)  # see the docstring
    session = contextlib.nullcontext()
    if backend == "ray":  # before the signal handlers: ray.init installs its own for SIGTERM
        from stiffflop_learning.experiment.rollouts.ray_backend import RaySession

        session = RaySession(address, workers)
        workers = session.cpus
    workers = (os.cpu_count() or 1) if workers is None else workers
    done = schedule.Progress()
    signals: list = []  # received by ``_signals_raise``
    total = config.budget * config.runs * len(config.methods)
    bar = tqdm(total=total, unit="rollout", desc="search", disable=not progress, leave=False)
    try:
        pool = make_pool(backend, session, demo, evaluator, workers, ray_tasks)
        with session, _signals_raise(signals), pool:
            config.write(out_dir)
            if hasattr(pool, "start"):
                pool.start()  # the workers import and set up while this process simulates
            imitation = evaluate_policy(demo.policy, demo.decoder, evaluator)
            done.new += 1  # rollout 0 of every run: simulated here, once for all
            retargeted = evaluator.evaluate(demo.cc_retargeted, demo.t)
            results, timing = {}, {}
            for name in config.methods:
                started = time.perf_counter()
                results[name], n_new = schedule.search(
                    name, config, demo, pool, imitation, out_dir, bar, done
                )
                seconds = time.perf_counter() - started
                timing[name] = {
                    "backend": backend,
                    "ray_tasks": ray_tasks if backend == "ray" else None,
                    "workers": workers,
                    "wall_time_s": seconds,
                    "rollouts": n_new,
                    "rollouts_per_second": n_new / seconds if seconds > 0 else None,
                }
            restarts = pool.restarts
    except KeyboardInterrupt as interrupt:  # ours (``_Signal``), or Ray's stand-in for it
        if not signals:
            raise  # not a signal these handlers saw
        raise ExperimentInterrupted(done.saved, getattr(interrupt, "signum", signals[-1])) from None
    finally:
        bar.close()
        totals = _add_timing(out_dir, time.perf_counter() - wall, done.new)

    primary = results[config.methods[0]]
    best_run = max(range(config.runs), key=lambda i: primary[i].rewards.max())
    history = primary[best_run]
    best_policy = history.policies[history.best_index]
    with threadpool_limits(1):  # decoded as in the rollouts (``RolloutPool``)
        best_cc = demo.decoder.cc(best_policy)
    refined = history.best  # a slim rollout: the video simulates its record again below
    if refined is None:  # resumed: not in memory
        with threadpool_limits(1):
            refined = evaluate_policy(best_policy, demo.decoder, evaluator)
    summary = reporting.build_report(
        config=config,
        demo=demo,
        imitation=imitation,
        retargeted=retargeted,
        results=results,
        best={"method": config.methods[0], "run": best_run, "rollout": history.best_index},
        cost=reporting.RunCost(
            workers=workers,
            wall_time_s=totals["wall_time_s"],
            simulated_rollouts=totals["rollouts"],
        ),
    )
    summary["timing"] = timing  # per method, this invocation only (the totals: every one)
    summary["worker_restarts"] = restarts
    reporting.write_policy(out_dir / "policy.npz", config, demo, best_policy, best_cc, refined)
    figures.plot_convergence(out_dir / "convergence.png", summary)
    figures.plot_tips(
        out_dir / "tips.png", demo, imitation, refined, config.evaluator, demo_name=config.demo
    )
    if config.method == "both":
        figures.plot_sample_efficiency(out_dir / "sample_efficiency.png", summary)
    if options.video is not None:
        from stiffflop_learning.experiment.outputs.video import write_video

        # the one physics record: the refined rollout again (the search's numbers, bit for
        # bit), or its physics run after kinematic rollouts
        physics = evaluator if isinstance(evaluator, PhysicsEvaluator) else None
        physics = physics or PhysicsEvaluator(demo.goal, config)
        with threadpool_limits(1):
            record = physics.run(best_cc, demo.t, record=True)
        markers = demo.goal.reshape(3, 3)
        write_video(
            out_dir / "reach.mp4", record, markers, config, options.video, progress=progress
        )
    summary["total_wall_time_s"] = time.perf_counter() - wall
    reporting.write_report(out_dir / "report.json", summary)
    return summary

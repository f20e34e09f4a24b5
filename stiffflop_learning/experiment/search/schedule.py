"""Advance the runs of one method concurrently over a rollout pool, keeping every worker busy.

Each run asks its search for a batch (``n_initial`` policies at the start, then one per
iteration); the batch's rollouts go into the pool at once, and as soon as the last of them is
back the run is told them *in the order it asked*, its checkpoint is written, and it asks for
its next batch.  No run waits for another, so with several runs the pool always holds work
(30 runs at 2 workers: 28 or more rollouts queued at any time), and the numbers of every run
are those of the run alone: its rollouts are deterministic functions of its policies, and its
search sees them in one fixed order whatever the pool's completion order.

The demonstration's own policy is not simulated again: its rollout (``imitation``, simulated
once) stands for it.
"""

from __future__ import annotations

import copy
import dataclasses
import time

import numpy as np

from stiffflop_learning.experiment.search.history import History, load_checkpoint, save_checkpoint
from stiffflop_learning.experiment.search.search import make_search
from stiffflop_sim.errors import UserInputError

__all__ = ["CHECKPOINT_EVERY_S", "Progress", "Run", "advance", "search", "steps"]

# at most this long between checkpoint writes (s): what a kill -9 or a power cut can lose
CHECKPOINT_EVERY_S = 10.0


@dataclasses.dataclass
class Run:
    """One run of a method: its index, search, history and the batch in flight (a list of
    [policy, rollout or None] in the order asked)."""

    index: int
    search: object
    history: History
    batch: list | None = None
    on_disk: int = 0  # rollouts in its checkpoint file


def advance(runs, pool, budget, demo_policy, imitation, on_told) -> None:
    """Run every run in ``runs`` to ``budget`` rollouts over ``pool``.

    ``pool`` has ``submit(key, policy)``, ``next_done() -> (key, rollout)`` and ``pending``
    (``RolloutPool``, ``ray_backend.RayPool``).  ``on_told(run, rollouts)`` is called after
    ``rollouts`` were told to ``run``'s search and added to its history (the caller writes its
    checkpoint there).
    """
    for _ in steps(runs, pool, budget, demo_policy, imitation, on_told):
        pass


def steps(runs, pool, budget, demo_policy, imitation, on_told):
    """``advance`` as a generator: it pauses (yields None) after the first batches were asked
    and after every rollout taken back (its run told, when that completed a batch), so that a
    caller can act between batches (``ray_runs``: a snapshot of a run every few seconds)."""
    by_index = {run.index: run for run in runs}
    for run in runs:
        _ask(run, pool, budget, demo_policy, imitation, on_told)
    yield
    while pool.pending:
        (index, k), rollout = pool.next_done()
        run = by_index[index]
        run.batch[k][1] = rollout
        if all(r is not None for _, r in run.batch):
            _tell(run, on_told)
            _ask(run, pool, budget, demo_policy, imitation, on_told)
        yield


def _ask(run: Run, pool, budget, demo_policy, imitation, on_told) -> None:
    while run.history.n < budget:
        policies = run.search.ask(budget - run.history.n)
        run.batch = []
        for k, policy in enumerate(policies):
            is_demo = np.array_equal(policy, demo_policy)
            run.batch.append([policy, imitation if is_demo else None])
            if not is_demo:
                pool.submit((run.index, k), policy)
        if any(r is None for _, r in run.batch):
            return  # the pool has its work; ``advance`` tells the run when it is back
        _tell(run, on_told)  # nothing to simulate (the demonstration alone): next batch


def _tell(run: Run, on_told) -> None:
    policies = [p for p, _ in run.batch]
    rollouts = [r for _, r in run.batch]
    run.search.tell(policies, rollouts)
    for policy, rollout in run.batch:
        run.history.add(policy, rollout)
    run.batch = None
    on_told(run, rollouts)


class Progress:
    """Rollouts checkpointed so far, across methods (for the interrupt message), and those
    simulated by this invocation (for the cumulative timing)."""

    def __init__(self):
        self.saved = 0
        self.new = 0


def search(method, config, demo, pool, imitation, out_dir, bar, progress: Progress):
    """Run every run of ``method`` to ``config.budget`` rollouts; returns (histories, told):
    over ``pool``'s rollouts, or, for ``ray_runs.RayRuns``, each run as one Ray task."""
    runs = _load_runs(method, config, demo, out_dir, progress)
    bar.update(sum(run.history.n for run in runs))
    if getattr(pool, "runs_as_tasks", False):
        told = pool.advance(runs, method, config.budget, imitation, out_dir, bar, progress)
        return [run.history for run in runs], told
    checkpoints = _Checkpoints(out_dir, method, progress)
    told = []

    def on_told(run: Run, rollouts: list) -> None:
        progress.new += sum(r is not imitation for r in rollouts)
        told.append(len(rollouts))
        bar.update(len(rollouts))
        checkpoints.told(run)

    try:
        advance(runs, pool, config.budget, demo.policy, imitation, on_told)
    finally:  # finished, interrupted, or failed: every run's last consistent state is kept
        checkpoints.flush()
    return [run.history for run in runs], sum(told)


def _load_runs(method, config, demo, out_dir, progress: Progress) -> list[Run]:
    """The runs of ``method``, each from its checkpoint in ``out_dir`` where it has one."""
    seeds = np.random.SeedSequence(config.seed).spawn(config.runs)
    runs = []
    for index, seed in enumerate(seeds):
        search, history = make_search(method, demo, config, seed), History(demo.policy.size)
        load_checkpoint(out_dir, method, index, history, search)
        if history.n > config.budget:
            done = history.n - config.n_initial
            raise UserInputError(
                f"--iterations {config.iterations} is fewer than the {done} iterations already "
                f"in the checkpoint of {method} run {index}; allowed: --iterations >= {done}"
            )
        runs.append(Run(index, search, history, on_disk=history.n))
        progress.saved += history.n
    return runs


class _Checkpoints:
    """Writes the runs' checkpoints: a run's first told batch at once, then the runs told since
    the last write every ``CHECKPOINT_EVERY_S`` at most, and all of them at the end (also after
    Ctrl-C, SIGTERM or an error).  A checkpoint is the whole run (about 200 kB of JSON at 100
    rollouts, 40 ms to encode and write): after every rollout, the 30-run experiment spent
    about a minute of the driver's CPU on them.  What is written is the run as it was told
    (a snapshot taken then): by the time of the write its search has asked for its next batch,
    and a resume must ask for it again."""

    def __init__(self, out_dir, method: str, progress: Progress):
        self.out_dir, self.method, self.progress = out_dir, method, progress
        self.dirty: dict[int, tuple] = {}  # run index -> (run, history copy, search state)
        self.last = time.monotonic()

    def told(self, run: Run) -> None:
        self.dirty[run.index] = (run, _copy_history(run.history), _State(run.search.state_dict()))
        if run.on_disk == 0:  # its first batch: the initial rollouts are the most to lose
            self._save(run.index)
        if time.monotonic() - self.last >= CHECKPOINT_EVERY_S:
            self.flush()

    def flush(self) -> None:
        for index in sorted(self.dirty):
            self._save(index)
        self.last = time.monotonic()

    def _save(self, index: int) -> None:
        run, history, state = self.dirty.pop(index)
        save_checkpoint(self.out_dir, self.method, index, history, state)
        self.progress.saved += history.n - run.on_disk
        run.on_disk = history.n


class _State:
    """A search's ``state_dict()`` taken earlier, for ``save_checkpoint``."""

    def __init__(self, state: dict):
        self._state = state

    def state_dict(self) -> dict:
        return self._state


def _copy_history(history: History) -> History:
    """A copy that later ``add``s leave alone: every array and list copied, not the record."""
    snapshot = copy.copy(history)
    for name, value in vars(history).items():
        if isinstance(value, np.ndarray | list):
            setattr(snapshot, name, value.copy())
    snapshot.best = None  # not saved; its physics record is large
    return snapshot

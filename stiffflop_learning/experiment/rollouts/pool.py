"""``RolloutPool``: evaluate policies in this process or in worker processes, as a queue.

The experiment's scheduler (``schedule.advance``) submits each rollout under a key and takes
finished ones back in any order (``submit``/``next_done``); a run's search is told its
rollouts in the order it asked for them, so the numbers never depend on which worker was
faster.  ``map`` evaluates a list in order.  ``ray_backend.RayPool`` offers the same methods on
Ray.  The rollouts go to the workers in batches (``chunks.Chunks``): a worker runs a batch's
physics on one ``mujoco.batch.Batch`` (``evaluators.evaluate_batch``), and a rollout's numbers
do not depend on the batch it ran in.

Each worker builds its evaluator once (model, controller) in the pool's initializer.  Rollouts
are deterministic (the controller is reset per run) and nothing random runs in the workers, so
results are identical for any number of workers.  Unless ``keep_records``, rollouts are
simulated without a ``RunRecord`` (``evaluator.with_records(False)``: the physics runs in C
between control updates, and a slim ``Rollout`` of ~10 kB travels back instead of ~4 MB; the
numbers are the same to the bit): the experiment re-simulates the one rollout whose record it
needs.

What a long run on a shared machine needs from a pool:

- **A dead worker does not hang the run.** ``multiprocessing.Pool`` replaces a killed worker
  and loses its task, so the caller waits forever.  ``concurrent.futures`` marks the pool
  broken instead (``BrokenProcessPool``); this pool then starts a fresh one and re-submits
  every rollout that had not come back.  They are deterministic, so the numbers are those of
  an uninterrupted run.  A pool that breaks ``MAX_RESTARTS`` times in a row without a single
  rollout coming back is an error (e.g. every worker is killed for memory).
- **Ctrl-C and SIGTERM stop it at once and quietly.** Workers ignore SIGINT (the terminal
  sends it to the whole process group), so only the main process sees it; SIGTERM ends a
  worker without a traceback.  In the main process no handler runs inside the executor's
  own code (a half-done ``submit`` could start a worker the pool does not know of): its
  calls run under ``interrupts.deferred`` and its wait polls every ``POLL_S``, so the
  caller's handler raises between them, within ``POLL_S``; the pool then kills the workers
  (with signals held off again, so a second Ctrl-C cannot cut that short) and re-raises, and
  the caller says how to resume.
- **No orphans.** A worker ends within ``interrupts.PARENT_POLL_S`` of its parent's death,
  whatever killed the parent (``kill -9`` included): Linux's ``PR_SET_PDEATHSIG`` when the
  worker was started from the main thread (the signal follows the starting *thread*), and a
  thread that watches ``os.getppid()`` in every worker (``interrupts.die_with_parent``).
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import signal
import threading
from concurrent.futures.process import BrokenProcessPool

import numpy as np
from threadpoolctl import threadpool_limits

from stiffflop_learning.experiment.rollouts.chunks import MAX_BATCH, Chunks
from stiffflop_learning.experiment.rollouts.evaluators import Rollout, evaluate_batch
from stiffflop_sim import interrupts

__all__ = ["MAX_RESTARTS", "POLL_S", "RolloutPool", "WorkersKeepDying"]

MAX_RESTARTS = 3  # consecutive broken pools with no rollout back before giving up
POLL_S = 0.1  # the wait for a rollout returns this often, to let a signal through


class WorkersKeepDying(RuntimeError):
    """The pool broke ``MAX_RESTARTS`` times in a row without returning a rollout."""


def keep_dying_message(what: str = "rollout workers") -> str:
    return (
        f"the {what} died {MAX_RESTARTS} times in a row without finishing a rollout (killed "
        'for memory? or, from a script of your own, no `if __name__ == "__main__":` guard: '
        "each spawned worker re-runs the script); the checkpoints are kept: continue with "
        "--resume, perhaps with fewer --workers"
    )


_WORKER: dict = {}


def _init_worker(decoder, evaluator, owner: int, deathsig: bool) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the main process's to handle
    interrupts.die_with_parent(owner, deathsig=deathsig)  # no orphans (module docstring)
    threadpool_limits(1)  # see ``RolloutPool``
    evaluator.setup()
    _WORKER.update(decoder=decoder, evaluator=evaluator)


def _work(policies: np.ndarray) -> list[Rollout]:
    """The rollouts of a batch of policies (B, P), in order (``evaluate_batch``)."""
    return evaluate_batch(policies, _WORKER["decoder"], _WORKER["evaluator"])


def _ready() -> None:
    """A task that only makes the executor start a worker (``RolloutPool.start``)."""


class _Executor(concurrent.futures.ProcessPoolExecutor):
    """Tells each worker it starts whether ``PR_SET_PDEATHSIG`` applies: only when the thread
    starting it (the one that submits) is the main thread, which lives as long as this
    process; a worker started from another thread would be killed when that thread ends.
    Without ``_spawn_process`` (another Python) every worker relies on its watching thread."""

    def _spawn_process(self):
        main = threading.current_thread() is threading.main_thread()
        self._initargs = (*self._initargs[:-1], main)
        super()._spawn_process()


class RolloutPool:
    """Evaluate policies with ``workers`` processes (1: in this process, when asked for).

    Use as a context manager.  ``submit(key, policy)`` queues a rollout; ``next_done()``
    returns ``(key, rollout)`` of a finished one (the earliest submitted among those finished);
    ``pending`` counts those not yet returned.  ``map(policies)`` returns rollouts in order.
    ``keep_records=False`` simulates without physics records (module docstring).
    ``max_batch``: the most rollouts a worker runs as one batch (``chunks.MAX_BATCH``).

    Inside the pool (and in every worker) BLAS runs one thread (``threadpoolctl``): the
    rollouts' matrices are tiny, so threads only add overhead and, with rollouts already one
    per core, contention (measured on 2 cores while another process ran: decoding a policy
    took 1.49 s with OpenBLAS' default threads, 0.016 s with one); and a reduction split over
    another number of threads rounds differently, which would make the numbers depend on the
    machine.
    """

    backend = "process"

    def __init__(
        self,
        decoder,
        evaluator,
        workers: int = 1,
        *,
        keep_records: bool = True,
        max_batch: int = MAX_BATCH,
    ):
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers={workers!r}; must be an integer >= 1")
        self.decoder, self.workers = decoder, workers
        self.evaluator = evaluator.with_records(keep_records)
        self.restarts = 0  # broken pools replaced so far (for the record)
        self._executor = None
        self._chunks = Chunks(workers, max_batch)
        self._futures: dict = {}  # future -> the seqs of its batch
        self._failures_in_a_row = 0

    def __enter__(self) -> RolloutPool:
        self._blas = threadpool_limits(1)
        return self

    def __exit__(self, *exc) -> None:
        self.close(kill=exc[0] is not None)
        self._blas.restore_original_limits()

    # ---- the executor -------------------------------------------------------------------
    def _start(self) -> concurrent.futures.ProcessPoolExecutor:
        if self._executor is None:
            self._executor = _Executor(
                self.workers,
                mp_context=multiprocessing.get_context("spawn"),  # no forked MuJoCo/GL state
                initializer=_init_worker,
                initargs=(self.decoder, self.evaluator, os.getpid(), False),
            )
        return self._executor

    def start(self) -> None:
        """Start the workers now rather than at the first ``submit``: they import, load the
        model and set up while this process does something else (``runner.reproduce``: its
        own rollouts).  The executor starts a worker per task submitted while none is idle,
        so one empty task per worker starts them all.  A no-op with one worker."""
        if self.workers == 1 or self._executor is not None:
            return
        with interrupts.deferred():
            executor = self._start()
            try:
                for _ in range(self.workers):
                    executor.submit(_ready)
            except BrokenProcessPool:  # ``next_done`` replaces it
                pass

    def worker_pids(self) -> list[int]:
        """PIDs of the running workers (empty before the first rollout or with one worker)."""
        if self._executor is None:
            return []
        return [p.pid for p in list(self._executor._processes.values())]  # noqa: SLF001

    def close(self, *, kill: bool = False) -> None:
        """Shut the workers down; ``kill`` ends them at once (after an interrupt or error).
        Rollouts not yet returned are dropped."""
        executor, self._executor = self._executor, None
        self._chunks.clear()
        self._futures.clear()
        if executor is None:
            return
        if not kill:
            try:
                executor.shutdown(wait=True)
                return
            except BaseException:  # Ctrl-C while the workers finish: they are killed
                _kill(executor)
                raise
        _kill(executor)

    # ---- evaluation ---------------------------------------------------------------------
    @property
    def pending(self) -> int:
        return self._chunks.pending

    def submit(self, key, policy) -> None:
        """Queue the rollout of ``policy``; ``next_done`` gives it back with ``key``.  It is
        sent to a worker with the next batch (``_dispatch``)."""
        self._chunks.add(key, policy)
        if self.workers > 1:
            self._dispatch()

    def _dispatch(self) -> None:
        """Send the unsent rollouts in batches while batches in flight leave a slot free."""
        while (seqs := self._chunks.next_chunk(len(self._futures))) is not None:
            policies = self._chunks.policies(seqs)
            with interrupts.deferred():
                try:
                    self._futures[self._start().submit(_work, policies)] = seqs
                except BrokenProcessPool:  # found broken: ``next_done`` replaces it
                    self._futures[_broken_future()] = seqs

    def next_done(self) -> tuple[object, Rollout]:
        """``(key, rollout)`` of a finished rollout; blocks until one is."""
        if not self._chunks.pending:
            raise RuntimeError("next_done() with no rollout pending")
        if self.workers == 1:  # the evaluator sets itself up on first use
            done = self._chunks.pop_done()
            if done is None:
                seqs = self._chunks.next_chunk(0)
                policies = self._chunks.policies(seqs)
                self._chunks.finished(seqs, evaluate_batch(policies, self.decoder, self.evaluator))
                done = self._chunks.pop_done()
            return done
        try:
            return self._next_from_pool()
        except BaseException:
            self.close(kill=True)  # interrupt, dead workers, or a bug: no orphaned workers
            raise

    def _next_from_pool(self) -> tuple[object, Rollout]:
        while True:
            done = self._chunks.pop_done()
            if done is not None:
                return done
            self._dispatch()
            with interrupts.deferred():  # a signal is raised below, out of the executor
                ready, _ = concurrent.futures.wait(
                    self._futures, POLL_S, return_when=concurrent.futures.FIRST_COMPLETED
                )
            if not ready:
                continue
            future = min(ready, key=lambda f: self._futures[f][0])
            try:
                rollouts = future.result()
            except BrokenProcessPool:
                self._restart()
                continue
            self._failures_in_a_row = 0
            self._chunks.finished(self._futures.pop(future), rollouts)

    def _restart(self) -> None:
        """Replace a broken pool and send again every rollout not yet back, in order."""
        self._failures_in_a_row += 1
        self.restarts += 1
        if self._failures_in_a_row >= MAX_RESTARTS:
            raise WorkersKeepDying(keep_dying_message())
        lost = [seq for seqs in self._futures.values() for seq in seqs]
        executor, self._executor = self._executor, None
        self._futures.clear()
        if executor is not None:
            _kill(executor)
        self._chunks.resend(lost)
        self._dispatch()

    def map(self, policies) -> list[Rollout]:
        """Rollouts of ``policies``, in order (nothing else may be pending)."""
        if self.pending:
            raise RuntimeError("map() while other rollouts are pending")
        for index, policy in enumerate(policies):
            self.submit(index, policy)
        out: dict = {}
        while self.pending:
            index, rollout = self.next_done()
            out[index] = rollout
        return [out[i] for i in range(len(out))]


def _kill(executor: concurrent.futures.ProcessPoolExecutor) -> None:
    """Kill the workers of ``executor`` and wait for them (a second Ctrl-C waits too)."""
    with interrupts.deferred():
        processes = list((executor._processes or {}).values())  # noqa: SLF001
        executor.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            if process.is_alive():
                process.kill()
        for process in processes:
            process.join(timeout=5)


def _broken_future() -> concurrent.futures.Future:
    future = concurrent.futures.Future()
    future.set_exception(BrokenProcessPool("the pool was found broken at submit"))
    return future

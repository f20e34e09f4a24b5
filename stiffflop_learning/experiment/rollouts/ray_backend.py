"""Rollouts as Ray tasks: ``stiffflop reproduce --backend ray [--address ADDR]``.

``RaySession`` joins the Ray cluster at ``address`` (``HOST:PORT`` of its head node,
``ray://HOST:PORT`` for Ray Client, or ``auto`` for the one started on this machine), or
starts a local Ray with ``workers`` CPUs when there is none; a Ray that this process already
initialised (a notebook, the tests) is used as it is.  ``RayPool`` has ``RolloutPool``'s
queue methods (``submit``, ``next_done``, ``pending``, ``map``), so ``schedule.advance`` runs
the runs of a method over the cluster's CPUs exactly as over local processes.

Bit-identical to the process pool: a rollout is a pure function of its policy, the decoder and
the evaluator, which are put into the object store once and set up once per Ray worker process
(cached under their object id); each worker runs BLAS on one thread, as the pool's workers do;
every random number is drawn by the searches in the driver.  Every node must therefore have
the same versions of this package and its dependencies installed (``pip install .[ray]``).

Failures: Ray re-runs a rollout whose worker or node died (``MAX_RESTARTS`` times, then
``WorkersKeepDying``); an exception in a rollout is a bug and propagates with its traceback.

Ctrl-C and SIGTERM: no signal handler ever runs inside a Ray call.  Every call into Ray runs
under ``interrupts.deferred`` and every wait polls with a ``POLL_S`` timeout, so the signal is
raised between two Ray calls (the caller's handler: ``runner`` says how to resume), within
``POLL_S``.  The tasks still running are then stopped without ``ray.cancel``: in Ray 2.61 a
cancel that meets the task's completion (its reply is in, not yet recorded) aborts the
driver's core worker (``task_manager.cc: Check failed: it != submissible_tasks_.end() Tried to
complete task that was not pending``; a loop cancelling 100 short tasks at a time hit it
within a minute, with ``force=True`` or without).  A session this process connected
(``RaySession.started``) is shut down instead: the driver's job ends and Ray stops the job's
tasks itself.  Only in a Ray this process inherited (a notebook's), which it must not shut
down, are the unfinished tasks cancelled, and that race remains there.

No orphans: on Linux a local Ray (no ``address``) is started by a watchdog process
(``interrupts.OwnedTree``) that kills all of it, its raylet's agents and workers included, as
soon as this process is gone, even after ``kill -9`` (started by ``ray.init`` in this process,
Ray kills its raylet and GCS with the driver, but the agents and idle workers lived on for
about a minute); this process then joins it as it would join a cluster.  Elsewhere
``ray.init`` starts it in this process, as before.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import sys
import time

import numpy as np
from threadpoolctl import threadpool_limits

from stiffflop_learning.experiment.rollouts.chunks import Chunks
from stiffflop_learning.experiment.rollouts.evaluators import Rollout, evaluate_batch
from stiffflop_learning.experiment.rollouts.pool import MAX_RESTARTS, WorkersKeepDying
from stiffflop_sim import interrupts
from stiffflop_sim.errors import UserInputError

__all__ = [
    "POLL_S",
    "RayPool",
    "RaySession",
    "RayTasks",
    "check_address",
    "import_ray",
    "worker_context",
]

INSTALL_HINT = "pip install 'stiffflop-sim[ray]' (in a checkout: .venv/bin/pip install -e '.[ray]')"
# a head node answers a TCP connect in milliseconds; ray.init itself retries for minutes
CONNECT_TIMEOUT_S = 5.0
POLL_S = 0.1  # a wait on Ray returns this often, to let a signal through (module docstring)
HEAD_START_TIMEOUT_S = 300.0  # a local Ray starts in ~5 s; far more on a loaded machine

# The local Ray's head, run by ``interrupts.OwnedTree``: starts Ray with argv[1] CPUs, prints
# its address, and waits to be killed.
_HEAD = """
import logging, os, sys, threading
import ray
ray.init(num_cpus=int(sys.argv[1]), include_dashboard=False, log_to_driver=False,
         logging_level=logging.ERROR)
print(ray.get_runtime_context().gcs_address, flush=True)
os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
threading.Event().wait()
"""


def import_ray():
    """The ``ray`` module, or ``UserInputError`` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise UserInputError(
            f"--backend ray needs the ray package, which is not installed: {INSTALL_HINT}"
        ) from None
    return ray


def check_address(address: str | None) -> None:
    """Refuse, in one line, a missing ``ray`` or an address where nothing listens (before
    ray.init retries it for minutes)."""
    import_ray()
    if address is None or address == "auto":
        return  # Ray finds the local cluster's address itself, or says there is none
    host, _, port = address.split("://", 1)[-1].rpartition(":")
    if not host or not port.isdigit():
        raise UserInputError(
            f"--address {address!r}; allowed: HOST:PORT of a Ray head node (port 6379 unless "
            "it was started with another), ray://HOST:PORT (Ray Client) or auto"
        )
    try:
        socket.create_connection((host.strip("[]"), int(port)), CONNECT_TIMEOUT_S).close()
    except OSError as error:
        raise UserInputError(
            f"--address {address}: no Ray cluster answers there ({error}); start one with "
            "`ray start --head` on that machine, or leave out --address for a local Ray"
        ) from None


class RaySession:
    """Connection to Ray for one experiment (context manager); ``cpus``: the cluster's CPUs."""

    def __init__(self, address: str | None = None, workers: int | None = None):
        self.ray = ray = import_ray()
        self.started = False
        self._head: interrupts.OwnedTree | None = None
        if ray.is_initialized():
            self.address = "already initialised"
        else:
            check_address(address)
            try:
                self._connect(address, workers or os.cpu_count() or 1)
            except ConnectionError as error:
                self._stop_head()
                raise UserInputError(
                    f"--address {address}: {error}; start one with `ray start --head`, or "
                    "leave out --address for a local Ray"
                ) from None
            except BaseException:  # Ctrl-C while Ray starts, or it failed: nothing left behind
                self._stop_head()
                raise
            self.started = True
            self.address = address or "local"
        with interrupts.deferred():
            self.cpus = int(ray.cluster_resources().get("CPU", 1))

    def _connect(self, address: str | None, cpus: int) -> None:
        options = {}
        if address is None and _can_own_processes():
            address = self._start_head(cpus)
        elif address is None:
            options = {"num_cpus": cpus}
        with interrupts.deferred():
            self.ray.init(
                address=address,
                include_dashboard=False,
                log_to_driver=False,  # rollouts print nothing; errors come back as such
                logging_level=logging.ERROR,  # no "Started a local Ray instance."
                **options,
            )

    def _start_head(self, cpus: int) -> str:
        """Start a local Ray under a watchdog (module docstring); returns its address."""
        env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}  # a Ray of its own
        with interrupts.deferred():
            self._head = interrupts.OwnedTree([sys.executable, "-c", _HEAD, str(cpus)], env=env)
        deadline = time.monotonic() + HEAD_START_TIMEOUT_S
        while True:  # in steps of POLL_S, so that Ctrl-C gets through
            with interrupts.deferred():
                line = self._head.readline(POLL_S)
            if line:
                return line
            if self._head.process.poll() is not None or time.monotonic() > deadline:
                why = self._head.stderr_tail() or "no address within the time allowed"
                raise RuntimeError(f"the local Ray did not start: {why}")

    def _stop_head(self, wait: bool = True) -> None:
        head, self._head = self._head, None
        if head is not None:
            with interrupts.deferred():
                head.stop(timeout_s=10.0 if wait else 0.0)

    def __enter__(self) -> RaySession:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self, *, tasks_running: bool = False) -> None:
        """Shut down a Ray this session started or joined (the cluster of a joined one keeps
        running; a local one is killed, all of it); an inherited one is left as it is.

        ``tasks_running`` (after an interrupt or error): Ray stops them as the job ends, and
        its core worker, shutting down meanwhile, may log on stderr that it could not tell
        this driver a task will be retried ("task_manager.cc: Failed to push error to
        driver"): those lines are dropped.  A local Ray is then left to its watchdog to kill
        (a few tenths of a second), not waited for."""
        if self.started:
            self.started = False
            with interrupts.deferred(), _stderr_dropped(tasks_running):
                self.ray.shutdown()
            self._stop_head(wait=not tasks_running)


@contextlib.contextmanager
def _stderr_dropped(drop: bool = True):
    """File descriptor 2 on /dev/null for the block (where a C++ library writes)."""
    if not drop:
        yield
        return
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def _can_own_processes() -> bool:
    """Whether ``interrupts.OwnedTree`` works here (Linux: /proc and child subreapers)."""
    return sys.platform.startswith("linux") and os.path.isdir("/proc/self")


_CONTEXTS: dict = {}  # in each Ray worker: object id -> (decoder, evaluator)


def worker_context(context: list) -> tuple:
    """In a Ray worker: the tuple in ``context`` = [ObjectRef of (..., evaluator)] (in a list
    so that Ray passes the reference), fetched and its evaluator set up once per process."""
    import ray

    key = context[0].hex()
    if key not in _CONTEXTS:
        threadpool_limits(1)  # as in ``RolloutPool``'s workers: same numbers, no contention
        value = ray.get(context[0])
        value[-1].setup()
        _CONTEXTS.clear()  # one experiment at a time per worker process
        _CONTEXTS[key] = value
    return _CONTEXTS[key]


def _rollouts(context: list, policies: np.ndarray) -> list[Rollout]:
    """A batch of rollouts in a Ray worker (``evaluate_batch``: their physics on one
    ``mujoco.batch.Batch``); ``context``: [ObjectRef of (decoder, evaluator)]."""
    decoder, evaluator = worker_context(context)
    return evaluate_batch(policies, decoder, evaluator)


class RayTasks:
    """What both Ray schedulers share: the session's CPUs, one-CPU tasks of ``function``
    that Ray re-runs ``MAX_RESTARTS`` times when their worker dies, BLAS on one thread in the
    driver (as ``RolloutPool`` does), the tasks still running (``_running``) stopped on
    ``close``, at the end or after an interrupt or error, and a wait for the next finished
    task that lets signals through (module docstring)."""

    backend = "ray"

    def __init__(self, session: RaySession, function):
        self.ray = session.ray
        self._session = session
        self.workers = session.cpus
        self.restarts = 0  # Ray re-runs lost tasks itself; not counted here
        self._task = self.ray.remote(num_cpus=1, max_retries=MAX_RESTARTS)(function)
        self._running: dict = {}  # ObjectRef or ObjectRefGenerator -> what it computes

    def __enter__(self):
        self._blas = threadpool_limits(1)
        return self

    def __exit__(self, *exc) -> None:
        self.close()
        self._blas.restore_original_limits()

    def _died(self, what: str, error) -> WorkersKeepDying:
        """The error after Ray lost a task's worker ``MAX_RESTARTS + 1`` times (closed)."""
        self.close()
        return WorkersKeepDying(
            f"a Ray worker running {what} died {MAX_RESTARTS + 1} times ({error}); the "
            "checkpoints are kept: continue with --resume"
        )

    def _next_ready(self):
        """The first of ``_running`` that has a result (or a next one, for a generator)."""
        while True:
            with interrupts.deferred():
                ready, _ = self.ray.wait(list(self._running), num_returns=1, timeout=POLL_S)
            if ready:
                return ready[0]

    def _submit(self, *args):
        with interrupts.deferred():
            return self._task.remote(*args)

    def _get(self, ref):
        with interrupts.deferred():
            return self.ray.get(ref)

    def close(self) -> None:
        """Stop the tasks not yet returned: shut down a session this process started or
        joined, or else (an inherited Ray) cancel them (module docstring: why not always)."""
        running, self._running = list(self._running), {}
        if not running:
            return
        if self._session.started:
            self._session.close(tasks_running=True)
            return
        with interrupts.deferred():
            _, unfinished = self.ray.wait(running, num_returns=len(running), timeout=0)
            for task in unfinished:  # force: a task stopped midway never leaves its state
                self.ray.cancel(task, force=True)


class RayPool(RayTasks):
    """``RolloutPool``'s queue on Ray: one task per batch of rollouts (``chunks.Chunks``,
    ``2 x`` the session's CPUs batches in flight; module docstring)."""

    def __init__(self, decoder, evaluator, session: RaySession, *, keep_records: bool = False):
        super().__init__(session, _rollouts)
        self._chunks = Chunks(self.workers)
        with interrupts.deferred():
            self._context = [self.ray.put((decoder, evaluator.with_records(keep_records)))]

    @property
    def pending(self) -> int:
        return self._chunks.pending

    def submit(self, key, policy) -> None:
        self._chunks.add(key, policy)
        self._dispatch()

    def _dispatch(self) -> None:
        while (seqs := self._chunks.next_chunk(len(self._running))) is not None:
            self._running[self._submit(self._context, self._chunks.policies(seqs))] = seqs

    def next_done(self) -> tuple[object, Rollout]:
        """``(key, rollout)`` of a finished rollout; blocks until one is."""
        if not self._chunks.pending:
            raise RuntimeError("next_done() with no rollout pending")
        exceptions = self.ray.exceptions
        try:
            while (done := self._chunks.pop_done()) is None:
                self._dispatch()
                ref = self._next_ready()
                rollouts = self._get(ref)
                self._chunks.finished(self._running.pop(ref), rollouts)
            return done
        except (exceptions.WorkerCrashedError, exceptions.NodeDiedError) as error:
            raise self._died("a batch of rollouts", error) from None
        except BaseException:
            self.close()  # interrupt or a bug: nothing left running for this experiment
            raise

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

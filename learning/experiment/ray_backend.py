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
``WorkersKeepDying``); an exception in a rollout is a bug and propagates with its traceback;
Ctrl-C cancels the queued rollouts (the caller says how to resume).
"""

from __future__ import annotations

import logging
import os
import socket

import numpy as np
from threadpoolctl import threadpool_limits

from stiffflop_sim.errors import UserInputError

from .evaluators import Rollout, evaluate_policy
from .pool import MAX_RESTARTS, WorkersKeepDying

__all__ = ["RayPool", "RaySession", "RayTasks", "check_address", "import_ray", "worker_context"]

INSTALL_HINT = "pip install 'stiffflop-sim[ray]' (in a checkout: .venv/bin/pip install -e '.[ray]')"
# a head node answers a TCP connect in milliseconds; ray.init itself retries for minutes
CONNECT_TIMEOUT_S = 5.0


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
        if ray.is_initialized():
            self.address = "already initialised"
        else:
            check_address(address)
            options = {"num_cpus": workers or os.cpu_count() or 1} if address is None else {}
            try:
                ray.init(
                    address=address,
                    include_dashboard=False,
                    log_to_driver=False,  # rollouts print nothing; errors come back as such
                    logging_level=logging.ERROR,  # no "Started a local Ray instance."
                    **options,
                )
            except ConnectionError as error:
                raise UserInputError(
                    f"--address {address}: {error}; start one with `ray start --head`, or "
                    "leave out --address for a local Ray"
                ) from None
            self.started = True
            self.address = address or "local"
        self.cpus = int(ray.cluster_resources().get("CPU", 1))

    def __enter__(self) -> RaySession:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Shut down a Ray this session started (a joined or inherited one keeps running)."""
        if self.started:
            self.started = False
            self.ray.shutdown()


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


def _rollout(context: list, policy: np.ndarray) -> Rollout:
    """One rollout in a Ray worker; ``context``: [ObjectRef of (decoder, evaluator)]."""
    decoder, evaluator = worker_context(context)
    return evaluate_policy(policy, decoder, evaluator)


class RayTasks:
    """What both Ray schedulers share: the session's CPUs, one-CPU tasks of ``function``
    that Ray re-runs ``MAX_RESTARTS`` times when their worker dies, BLAS on one thread in the
    driver (as ``RolloutPool`` does), and the tasks still running (``_running``) cancelled on
    ``close``, at the end or after an interrupt or error."""

    backend = "ray"

    def __init__(self, session: RaySession, function):
        self.ray = session.ray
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

    def close(self) -> None:
        """Cancel the tasks not yet returned (their workers end; Ray starts new ones)."""
        running, self._running = list(self._running), {}
        for task in running:  # force: a task stopped midway never leaves its worker's state
            self.ray.cancel(task, force=True)  # a no-op for a finished one


class RayPool(RayTasks):
    """``RolloutPool``'s queue on Ray: one task per rollout (module docstring)."""

    def __init__(self, decoder, evaluator, session: RaySession, *, keep_records: bool = False):
        super().__init__(session, _rollout)
        self._context = [self.ray.put((decoder, evaluator.with_records(keep_records)))]

    @property
    def pending(self) -> int:
        return len(self._running)

    def submit(self, key, policy) -> None:
        policy = np.asarray(policy, dtype=float)
        self._running[self._task.remote(self._context, policy)] = key

    def next_done(self) -> tuple[object, Rollout]:
        """``(key, rollout)`` of a finished rollout; blocks until one is."""
        if not self._running:
            raise RuntimeError("next_done() with no rollout pending")
        exceptions = self.ray.exceptions
        try:
            [ref], _ = self.ray.wait(list(self._running), num_returns=1)
            key = self._running.pop(ref)
            return key, self.ray.get(ref)
        except (exceptions.WorkerCrashedError, exceptions.NodeDiedError) as error:
            raise self._died("a rollout", error) from None
        except BaseException:
            self.close()  # interrupt or a bug: nothing left running for this experiment
            raise

    def map(self, policies) -> list[Rollout]:
        """Rollouts of ``policies``, in order (nothing else may be pending)."""
        if self._running:
            raise RuntimeError("map() while other rollouts are pending")
        refs = [self._task.remote(self._context, np.asarray(p, dtype=float)) for p in policies]
        return self.ray.get(refs)

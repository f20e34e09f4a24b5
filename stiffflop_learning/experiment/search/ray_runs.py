"""Whole runs as Ray tasks: ``stiffflop reproduce --backend ray --ray-tasks runs``.

Each unfinished run of a method is one Ray task (one CPU) that runs the whole search inside
it: its own evaluator and a one-process ``RolloutPool``, driven by ``schedule.steps`` exactly
as the driver drives the runs over a pool of rollouts.  Against rollout tasks
(``ray_backend.RayPool``) this sends one task per run instead of one per rollout, and no
policy or rollout crosses the network between batches; it needs as many runs as CPUs to keep
the cluster busy (a run's rollouts are sequential inside its task).

The task cannot write the driver's disk (on a cluster it runs on another machine), so it is a
streaming generator: it yields a snapshot of its run (history, search state, rollouts simulated)
after its first batch when the run had nothing on disk, then at most every
``schedule.CHECKPOINT_EVERY_S`` of its own work, and at the end; the driver writes each one
as the run's checkpoint (atomically, ``history.save_checkpoint``), the same bytes the other
backends write for the same state.  A snapshot is the run as it was told, before its search
asks for the next batch (as ``schedule._Checkpoints``).

Resume: finished runs are kept as they are; every unfinished one is submitted again from its
checkpoint.  A run interrupted mid-way therefore restarts from its last driver-side
checkpoint (at most ``CHECKPOINT_EVERY_S`` of its work back), or from scratch if it had none,
and continues bit-identically: its search state and history travel to the task pickled.

Bit-identical to the process pool and to rollout tasks: the run's search, its seed and every
random number travel with it; its rollouts are deterministic and told in the order asked; BLAS
runs one thread in the task, as in the pool's workers.  Ray re-runs a task whose worker or
node died (``pool.MAX_RESTARTS`` times, then ``WorkersKeepDying``); it restarts from the snapshot
the task was submitted with, and yields the same snapshots again.  Ctrl-C and SIGTERM stop
every task (``ray_backend``'s module docstring: how, and why not with ``ray.cancel``).
"""

from __future__ import annotations

import pickle
import time

from stiffflop_learning.experiment.rollouts.pool import RolloutPool
from stiffflop_learning.experiment.rollouts.ray_backend import RayTasks, worker_context
from stiffflop_learning.experiment.search import schedule
from stiffflop_learning.experiment.search.history import save_checkpoint
from stiffflop_sim import interrupts

__all__ = ["RayRuns"]


def _whole_run(context: list, pickled_run: bytes, budget: int):
    """In a Ray worker: run the pickled ``schedule.Run`` to ``budget`` rollouts, yielding
    snapshots (module docstring) as (history, search state, rollouts simulated since the last
    snapshot).  The run travels pickled by us: the arrays Ray unpickles from its object store
    are read-only, and the search updates its own in place."""
    demo_policy, imitation, decoder, evaluator = worker_context(context)
    run = pickle.loads(pickled_run)  # noqa: S301 (our own bytes, from the driver)
    latest: list = []  # the run as last told: [history copy, search state]
    simulated = [0]

    def on_told(told: schedule.Run, rollouts: list) -> None:
        simulated[0] += sum(r is not imitation for r in rollouts)
        latest[:] = [schedule._copy_history(told.history), told.search.state_dict()]

    first, last = run.on_disk == 0, time.monotonic()
    with RolloutPool(decoder, evaluator, 1, keep_records=False) as pool:
        for _ in schedule.steps([run], pool, budget, demo_policy, imitation, on_told):
            if latest and (first or time.monotonic() - last >= schedule.CHECKPOINT_EVERY_S):
                yield (*latest, simulated[0])
                latest.clear()
                simulated[0], first, last = 0, False, time.monotonic()
    if latest:
        yield (*latest, simulated[0])


class RayRuns(RayTasks):
    """The runs of each method as Ray tasks, one per run (module docstring); in place of a
    rollout pool for ``schedule.search``, which calls ``advance``."""

    runs_as_tasks = True

    def __init__(self, demo, evaluator, session):
        super().__init__(session, _whole_run)
        self._demo, self._evaluator = demo, evaluator.with_records(False)
        self._context = None  # put into the object store with the first runs

    def advance(self, runs, method, budget, imitation, out_dir, bar, progress) -> int:
        """Run every unfinished run in ``runs`` to ``budget`` rollouts as one Ray task each,
        writing their checkpoints as snapshots come back; returns the rollouts told."""
        exceptions = self.ray.exceptions
        told = 0
        try:
            if self._context is None:
                demo = self._demo
                value = (demo.policy, imitation.without_record(), demo.decoder, self._evaluator)
                with interrupts.deferred():
                    self._context = [self.ray.put(value)]
            for run in runs:
                if run.history.n < budget:
                    self._running[self._submit(self._context, pickle.dumps(run), budget)] = run
            while self._running:
                task = self._next_ready()
                run = self._running[task]
                try:
                    with interrupts.deferred():
                        history, state, simulated = self.ray.get(next(task))
                except StopIteration:
                    del self._running[task]
                    continue
                save_checkpoint(out_dir, method, run.index, history, schedule._State(state))
                new = history.n - run.on_disk
                run.history, run.on_disk = history, history.n
                progress.saved += new
                progress.new += simulated
                told += new
                bar.update(new)
        except (exceptions.WorkerCrashedError, exceptions.NodeDiedError) as error:
            raise self._died(f"a whole run of {method}", error) from None
        except BaseException:
            self.close()  # interrupt or a bug: nothing left running for this experiment
            raise
        return told

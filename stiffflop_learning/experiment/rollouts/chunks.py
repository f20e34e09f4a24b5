"""The rollouts a pool was given, sent to its workers in batches: the queue both pools share
(``pool.RolloutPool``, ``ray_backend.RayPool``).

A worker evaluates a batch of rollouts at once (``evaluators.evaluate_batch``: the physics of
all of them on one ``mujoco.batch.Batch``, one batched controller update per control instant),
which costs less per rollout than one at a time, and gives each rollout the numbers it has
alone: a batch's composition changes nothing, so the pools' results are the same for any
number of workers and any batch sizes.

``Chunks`` keeps every rollout not yet returned in the order it was submitted, hands out the
next batch to send (``next_chunk``: the oldest unsent, sized so that ``slots`` batches keep
every worker busy, at most ``MAX_BATCH``), takes the results back (``finished``), and returns
the finished rollouts earliest-submitted first (``pop_done``).  A batch whose worker died goes
back to the front (``resend``).
"""

from __future__ import annotations

import collections

import numpy as np

__all__ = ["MAX_BATCH", "Chunks"]

# Rollouts per batch at most.  At 16 the batched controller update costs < 1 % of a batch's
# physics per control instant (one update, ~0.1 ms, against 16 arms of ~0.6 ms of mj_step),
# and a batch's references, stacked, take ~20 MB; larger batches only take longer to come
# back, which idles the runs waiting for them.
MAX_BATCH = 16


class Chunks:
    """Rollouts in batches for ``workers`` workers, ``2 * workers`` batches in flight (module
    docstring); ``max_batch``: the largest batch."""

    def __init__(self, workers: int, max_batch: int = MAX_BATCH):
        if isinstance(max_batch, bool) or not isinstance(max_batch, int) or max_batch < 1:
            raise ValueError(f"max_batch={max_batch!r}; must be an integer >= 1")
        self.slots, self.max_batch = 2 * workers, max_batch
        self._queue: collections.OrderedDict = collections.OrderedDict()  # seq -> (key, policy)
        self._unsent: collections.deque = collections.deque()  # seqs not yet sent, in order
        self._done: dict = {}  # seq -> rollout, finished and not yet returned
        self._seq = 0

    @property
    def pending(self) -> int:
        """Rollouts submitted and not yet returned by ``pop_done``."""
        return len(self._queue)

    @property
    def unsent(self) -> int:
        return len(self._unsent)

    def add(self, key, policy: np.ndarray) -> None:
        self._queue[self._seq] = (key, np.asarray(policy, dtype=float))
        self._unsent.append(self._seq)
        self._seq += 1

    def next_chunk(self, in_flight: int) -> list[int] | None:
        """The oldest unsent rollouts (their seqs) as the next batch, or None when none is
        unsent or ``slots`` batches are in flight: the unsent share the free slots evenly,
        up to ``max_batch`` each."""
        free = self.slots - in_flight
        if not self._unsent or free <= 0:
            return None
        size = min(self.max_batch, -(-len(self._unsent) // free))
        return [self._unsent.popleft() for _ in range(size)]

    def policies(self, seqs: list[int]) -> np.ndarray:
        """The policies of ``seqs``, stacked (B, P)."""
        return np.stack([self._queue[seq][1] for seq in seqs])

    def finished(self, seqs: list[int], rollouts: list) -> None:
        for seq, rollout in zip(seqs, rollouts, strict=True):
            self._done[seq] = rollout

    def resend(self, seqs: list[int]) -> None:
        """Put ``seqs`` (sent, lost) back at the front of the unsent, in submission order."""
        for seq in sorted(seqs, reverse=True):
            self._unsent.appendleft(seq)

    def pop_done(self) -> tuple | None:
        """(key, rollout) of the earliest-submitted finished rollout, or None."""
        if not self._done:
            return None
        seq = min(self._done)
        rollout = self._done.pop(seq)
        key, _ = self._queue.pop(seq)
        return key, rollout

    def clear(self) -> None:
        self._queue.clear()
        self._unsent.clear()
        self._done.clear()

"""The rollout pools send their rollouts in batches (``chunks.Chunks``), which a worker runs as
one ``mujoco.batch.Batch`` (``evaluators.evaluate_batch``): each physics rollout keeps the
numbers it has alone, whatever the batch size and the worker count."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.rollouts.chunks import Chunks
from stiffflop_learning.experiment.rollouts.evaluators import (
    evaluate_batch,
    evaluate_policy,
    make_evaluator,
)
from stiffflop_learning.experiment.rollouts.pool import RolloutPool


def test_the_unsent_share_the_free_slots_and_come_back_in_submission_order():
    chunks = Chunks(workers=2, max_batch=4)  # 4 slots
    for seq in range(10):
        chunks.add(f"k{seq}", np.full(3, float(seq)))
    first = chunks.next_chunk(in_flight=0)  # 10 unsent over 4 free slots: 3 each
    second = chunks.next_chunk(in_flight=1)  # 7 over 3
    assert first == [0, 1, 2] and second == [3, 4, 5]
    assert chunks.next_chunk(in_flight=4) is None  # every slot taken
    chunks.resend(second)  # a lost batch goes back to the front
    assert chunks.next_chunk(in_flight=1) == [3, 4, 5]
    np.testing.assert_array_equal(chunks.policies([4, 1])[:, 0], [4.0, 1.0])
    chunks.finished([2, 0, 1], ["r2", "r0", "r1"])
    assert [chunks.pop_done() for _ in range(3)] == [("k0", "r0"), ("k1", "r1"), ("k2", "r2")]
    assert chunks.pop_done() is None and chunks.pending == 7
    big = Chunks(workers=1, max_batch=2)
    for seq in range(9):
        big.add(seq, np.zeros(1))
    assert big.next_chunk(in_flight=0) == [0, 1]  # capped at max_batch


@pytest.mark.parametrize("max_batch", [0, -1, 2.5, True])
def test_a_bad_batch_size_is_refused(max_batch):
    with pytest.raises(ValueError, match="max_batch"):
        Chunks(workers=1, max_batch=max_batch)


@pytest.fixture(scope="module")
def physics():
    config = ExperimentConfig()
    demo = task.demonstration(config)
    evaluator = make_evaluator(config, demo.goal).with_records(False)
    rng = np.random.default_rng(11)
    scale = 0.03 * demo.natural_scale
    policies = [demo.policy + scale * rng.standard_normal(demo.policy.size) for _ in range(5)]
    alone = [evaluate_policy(p, demo.decoder, evaluator) for p in policies]
    return demo, evaluator, policies, alone


def _same(a, b) -> None:
    assert a.ok == b.ok and a.reward == b.reward and a.message == b.message
    np.testing.assert_array_equal(a.goal, b.goal)
    np.testing.assert_array_equal(a.tip_path, b.tip_path)


def test_a_batch_of_physics_rollouts_is_each_rollout_alone_to_the_bit(physics):
    demo, evaluator, policies, alone = physics
    for nthread in (1, 2):
        batched = evaluate_batch(policies, demo.decoder, evaluator, nthread=nthread)
        for a, b in zip(batched, alone, strict=True):
            _same(a, b)
    assert all(r.ok for r in alone) and len({r.reward for r in alone}) == 5


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # that policy's
def test_a_policy_that_does_not_decode_fails_in_a_batch_as_alone(physics):
    """(``test_kinematic_stack``'s overflowing policy: ``pipeline.DecodingError``.)"""
    demo, evaluator, policies, alone = physics
    decoder = dataclasses.replace(demo.decoder, channel_scale=demo.decoder.channel_scale * 1e12)
    overflowing = demo.policy.reshape(3, 2, -1).copy()
    overflowing[:, 0, 2:] = 1e300
    (batched,) = evaluate_batch([overflowing.reshape(-1)], decoder, evaluator)
    single = evaluate_policy(overflowing.reshape(-1), decoder, evaluator)
    assert not batched.ok and batched.message.startswith("policy could not be decoded")
    _same(batched, single)


@pytest.mark.parametrize(("workers", "max_batch"), [(1, 16), (1, 2), (2, 3)])
def test_the_pool_gives_each_physics_rollout_its_numbers_alone(physics, workers, max_batch):
    demo, evaluator, policies, alone = physics
    with RolloutPool(demo.decoder, evaluator, workers, max_batch=max_batch) as pool:
        for a, b in zip(pool.map(policies), alone, strict=True):
            _same(a, b)

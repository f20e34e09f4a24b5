"""stiffflop_learning.experiment.rollouts.kinematic_stack: a stack of policies evaluated in one
call gives the rollouts of ``evaluate_policy`` one at a time (numbers to 1e-12, failures the same
failures)."""

import dataclasses

import numpy as np
import pytest

from stiffflop_learning import retarget
from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.rollouts import evaluators, kinematic_stack

TOL = 1e-12


@pytest.fixture(scope="module")
def setting():
    config = ExperimentConfig()
    demo = task.demonstration(config)
    return demo, evaluators.KinematicEvaluator(demo.goal, config)


def one_at_a_time(policies, decoder, evaluator):
    return [evaluators.evaluate_policy(theta, decoder, evaluator) for theta in policies]


def assert_same_rollouts(batched, single):
    assert len(batched) == len(single)
    for b, s in zip(batched, single, strict=True):
        assert (b.ok, b.message, b.n_clipped, b.record) == (s.ok, s.message, s.n_clipped, s.record)
        assert b.reward == pytest.approx(s.reward, abs=TOL)
        for name in ("goal", "distances", "tip_path"):
            np.testing.assert_allclose(getattr(b, name), getattr(s, name), rtol=0, atol=TOL)
            assert np.array_equal(np.isnan(getattr(b, name)), np.isnan(getattr(s, name)))


def search_policies(demo, n, spread, seed):
    noise = np.random.default_rng(seed).standard_normal((n, demo.policy.size))
    return demo.policy + spread * demo.natural_scale * noise


def test_a_stack_gives_the_rollouts_and_cc_of_one_at_a_time(setting):
    demo, evaluator = setting
    huge = demo.policy.reshape(3, 2, -1).copy()
    huge[2, 0, 2:] = 1e200  # finite everywhere, decoded one at a time (attractor beyond 1e3)
    policies = np.concatenate(
        [
            demo.policy[None],
            search_policies(demo, 24, 0.03, 0),  # the search's initial spread
            search_policies(demo, 12, 1.0, 1),  # far from the demonstration
            huge.reshape(1, -1),
        ]
    )
    single = one_at_a_time(policies, demo.decoder, evaluator)
    assert all(r.ok for r in single)
    assert len({r.reward for r in single}) == len(policies)  # the stack is no repeat of one
    for chunk in (1, 5, kinematic_stack.DEFAULT_CHUNK, 100):
        assert_same_rollouts(
            kinematic_stack.evaluate_policies(policies, demo.decoder, evaluator, chunk=chunk),
            single,
        )
    cc, decoded = kinematic_stack._decode(policies, demo.decoder)
    assert decoded.tolist() == [True] * (len(policies) - 1) + [False]  # the huge one: alone
    expected = np.stack([demo.decoder.cc(theta) for theta in policies[:-1]])
    np.testing.assert_allclose(cc, expected, rtol=0, atol=TOL)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # that policy's
def test_policies_that_do_not_decode_fail_as_one_at_a_time(setting):
    demo, evaluator = setting
    # a channel scale that overflows the unscaled surfaces of a policy whose attractor is
    # finite (1e300 in the scaled channels): pipeline.DecodingError, a failed rollout
    decoder = dataclasses.replace(demo.decoder, channel_scale=demo.decoder.channel_scale * 1e12)
    overflowing = demo.policy.reshape(3, 2, -1).copy()
    overflowing[:, 0, 2:] = 1e300
    policies = np.concatenate(
        [search_policies(demo, 3, 0.03, 2), overflowing.reshape(1, -1), demo.policy[None]]
    )
    single = one_at_a_time(policies, decoder, evaluator)
    assert [r.ok for r in single] == [True, True, True, False, True]
    assert single[3].message.startswith("policy could not be decoded")
    assert_same_rollouts(kinematic_stack.evaluate_policies(policies, decoder, evaluator), single)
    alone = kinematic_stack.evaluate_policies(policies[3:4], decoder, evaluator)  # nothing decodes
    assert_same_rollouts(alone, single[3:4])


@pytest.mark.parametrize("what", ["non-finite", "not positive-definite"])
def test_policies_that_raise_raise_the_same(setting, what):
    demo, evaluator = setting
    bad = demo.policy.copy()
    if what == "non-finite":
        bad[4] = np.nan
    else:
        bad[6:12] = 1e8  # a main axis of length 2.4e8: the covariance does not factorise
    policies = np.stack([demo.policy, bad, demo.policy])
    with pytest.raises(ValueError) as alone:
        one_at_a_time(policies, demo.decoder, evaluator)
    assert what in str(alone.value)
    with pytest.raises(ValueError) as batched:
        kinematic_stack.evaluate_policies(policies, demo.decoder, evaluator)
    assert str(batched.value) == str(alone.value)


def test_other_evaluators_are_evaluated_one_at_a_time(setting):
    demo, evaluator = setting

    class Shifted(evaluators.KinematicEvaluator):
        def evaluate(self, cc, t):
            return super().evaluate(np.asarray(cc) + [0.001, 0.0, 0.0], t)

    other = Shifted(demo.goal, evaluator.config)
    policies = search_policies(demo, 3, 0.03, 3)
    batched = kinematic_stack.evaluate_policies(policies, demo.decoder, other)
    assert_same_rollouts(batched, one_at_a_time(policies, demo.decoder, other))
    assert batched[0].reward != one_at_a_time(policies[:1], demo.decoder, evaluator)[0].reward


def test_bad_stacks_are_refused(setting):
    demo, evaluator = setting
    with pytest.raises(ValueError, match=r"\(B, P\) stack"):
        kinematic_stack.evaluate_policies(demo.policy, demo.decoder, evaluator)
    with pytest.raises(ValueError, match="chunk=0"):
        kinematic_stack.evaluate_policies(demo.policy[None], demo.decoder, evaluator, chunk=0)


def test_to_modules_stack_is_to_modules_of_each_movement():
    rng = np.random.default_rng(5)
    angles = 0.2 * rng.standard_normal((4, 7, 9, 3))
    offsets = 0.01 + 0.002 * rng.random((4, 7, 9))
    limits = {"rest_length": 0.04, "max_elongation": 0.8, "max_beta": 2.0, "clip": True}
    for options in ({}, limits):
        stacked = retarget.to_modules_stack(angles, offsets, 3, **options)
        pairs = zip(angles, offsets, strict=True)
        alone = np.stack([retarget.to_modules(a, o, 3, **options) for a, o in pairs])
        np.testing.assert_allclose(stacked, alone, rtol=0, atol=1e-14)
    with pytest.raises(ValueError, match=r"\(B, T, n, 3\)"):
        retarget.to_modules_stack(angles[0], offsets[0], 3)


def test_a_policy_gives_the_same_bits_in_any_stack_and_chunk(setting):
    # what keeps a search bit-identical at any worker count: a worker may evaluate one policy
    # (a stack of one) or many, and the numbers are the same
    demo, evaluator = setting
    policies = search_policies(demo, 21, 0.03, 4)
    whole = kinematic_stack.evaluate_policies(policies, demo.decoder, evaluator)
    for part, chunk in ((slice(None), 1), (slice(3, 17), 3), (slice(20, 21), 8)):
        some = kinematic_stack.evaluate_policies(
            policies[part], demo.decoder, evaluator, chunk=chunk
        )
        for a, b in zip(some, whole[part], strict=True):
            assert a.reward == b.reward
            assert np.array_equal(a.tip_path, b.tip_path) and np.array_equal(a.goal, b.goal)

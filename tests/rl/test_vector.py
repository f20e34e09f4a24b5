"""``make_vec("StiffFlop/Reach-v0")``: N arms stepped as one ``mujoco.batch.Batch``, the same
to the bit as N single environments (Gymnasium's sync vector env) with the same seeds."""

import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import stiffflop_sim.rl.gym_envs  # noqa: E402, F401  (registers StiffFlop/*)
from stiffflop_sim.errors import UserInputError  # noqa: E402
from stiffflop_sim.rl.vector import BatchedReach  # noqa: E402

N, LIMIT = 3, 0.2  # s: 20 steps an episode, so a 50-step run crosses two auto-resets


def _pair(**kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # make_vec warns of a missing autoreset mode
        batched = gymnasium.make_vec("StiffFlop/Reach-v0", num_envs=N, time_limit=LIMIT, **kwargs)
    sync = gymnasium.make_vec(
        "StiffFlop/Reach-v0", num_envs=N, vectorization_mode="sync", time_limit=LIMIT
    )
    return batched, sync


def test_make_vec_batches_the_arms_and_matches_the_sync_vector_env_to_the_bit():
    batched, sync = _pair(nthread=2)
    assert isinstance(batched.unwrapped, BatchedReach)
    # Gymnasium 1.4 has no vector-env checker (``env_match.check_environments_match`` takes
    # single environments); make_vec's own checks ran above with warnings as errors
    assert batched.action_space == sync.action_space
    assert batched.observation_space == sync.observation_space
    assert batched.metadata["autoreset_mode"] == sync.metadata["autoreset_mode"]
    rng = np.random.default_rng(0)
    a, _ = batched.reset(seed=11)
    b, _ = sync.reset(seed=11)
    np.testing.assert_array_equal(a, b)
    ends = 0
    for _ in range(45):
        action = rng.uniform(-1.2, 1.2, (N, 6)).astype(np.float32)  # beyond [-1, 1] too
        one, other = batched.step(action), sync.step(action)
        for mine, theirs in zip(one[:4], other[:4], strict=True):
            np.testing.assert_array_equal(mine, theirs)
        assert all(batched.single_observation_space.contains(row) for row in one[0])
        ends += int(one[3].sum())
    assert ends == 2 * N  # steps 20 and 41 of every arm end its episode (one reset step each)
    batched.close()
    sync.close()


def test_the_numbers_do_not_depend_on_the_thread_count():
    runs = []
    for threads in (1, 2):
        env = BatchedReach(4, nthread=threads, time_limit=LIMIT)
        env.reset(seed=5)
        rng = np.random.default_rng(1)
        rows = [env.step(rng.uniform(-1, 1, (4, 6)))[0] for _ in range(25)]
        runs.append(np.array(rows))
        env.close()
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"num_envs": 0}, "num_envs=0; allowed: an integer >= 1"),
        ({"num_envs": 2, "nthread": 0}, "nthread=0; allowed: an integer >= 1"),
        ({"num_envs": 2, "stiffness_actions": True}, "stiffness_actions=True is not batched"),
    ],
)
def test_what_is_not_batched_is_one_line(kwargs, message):
    with pytest.raises(UserInputError, match=message):
        BatchedReach(**kwargs)


def test_a_wrong_action_shape_and_a_step_before_reset_are_refused():
    env = BatchedReach(2, time_limit=LIMIT)
    with pytest.raises(UserInputError, match="before reset"):
        env.step(np.zeros((2, 6)))
    env.reset(seed=0)
    with pytest.raises(UserInputError, match=r"shape \(6,\); expected \(2, 6\)"):
        env.step(np.zeros(6))
    env.close()

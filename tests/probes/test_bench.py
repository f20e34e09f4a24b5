"""stiffflop_sim.probes.bench: the own-steps baseline replays a run's very steps (correctness
only)."""

import dataclasses

import mujoco
import pytest

from stiffflop_sim.control.controller import CCController
from stiffflop_sim.model import generator as model_module
from stiffflop_sim.probes import bench
from stiffflop_sim.run import Trajectory, run, trajectory


@pytest.fixture(scope="module")
def sweep_record():
    model = model_module.load_model()
    t, cc = trajectory.demo_trajectory("sweep", n_modules=2)
    t = t * (0.3 / t[-1])  # 0.3 s of the sweep: 240 steps, the arm moving and bending
    return model, run(CCController(model), Trajectory(t, cc))


def test_the_replay_is_the_runs_own_steps_to_the_bit(sweep_record):
    model, record = sweep_record
    rate, same = bench.replay_c(model, record, mujoco.MjData(model))
    assert same and rate > 0


def test_a_replay_of_other_steps_is_told_apart(sweep_record):
    model, record = sweep_record
    ctrl = record.ctrl.copy()
    ctrl[100:, 0] += 1.0  # 1 Pa more in one chamber from step 100 on
    _, same = bench.replay_c(model, dataclasses.replace(record, ctrl=ctrl), mujoco.MjData(model))
    assert not same

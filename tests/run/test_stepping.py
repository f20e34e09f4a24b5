"""The stepping loops keep the frames they copy whole per step and pick per block: the record
and the control trace are the same whatever the block size, and the recorded tips are the
plain-MuJoCo replay's."""

import numpy as np
import pytest

from stiffflop_sim.run import Trajectory, run, stepping, trace, trajectory
from stiffflop_sim.run.record import replay_tips


def _runs(m, ctl):
    t, cc = trajectory.demo_trajectory("sweep", n_modules=ctl.layout.n_modules)
    t = t * (0.3 / t[-1])  # 240 steps, 60 control updates
    return run(ctl, Trajectory(t, cc)), trace(ctl, Trajectory(t, cc))


@pytest.mark.parametrize("block", [1, 5, 16, 10_000])
def test_the_frame_block_size_changes_no_number(scene, controller, monkeypatch, block):
    m, ctl = scene, controller
    full, slim = _runs(m, ctl)
    monkeypatch.setattr(stepping, "FRAME_BLOCK", block)  # 1, 5: one update per block
    other_full, other_slim = _runs(m, ctl)
    for name in ("tip", "cc_measured", "qpos", "ctrl", "time"):
        np.testing.assert_array_equal(getattr(other_full, name), getattr(full, name))
    np.testing.assert_array_equal(other_slim.tip, slim.tip)
    np.testing.assert_array_equal(slim.tip, full.tip[:: ctl.steps_per_control])


def test_the_recorded_tip_is_the_replays(scene, controller, monkeypatch):
    m, ctl = scene, controller
    monkeypatch.setattr(stepping, "FRAME_BLOCK", 12)  # several blocks in the run
    full, _ = _runs(m, ctl)
    tips = replay_tips(m, full.qpos0, full.qvel0, full.ctrl, full.act0)
    np.testing.assert_array_equal(full.tip, tips)

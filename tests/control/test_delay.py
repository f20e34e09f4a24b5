"""The valves' dead time (``pneumatic.delay``) in controlled runs: the model carries it, and a
command reaches the chambers a whole number of control periods after it was computed."""

from __future__ import annotations

import numpy as np
import pytest

from stiffflop_sim.control import CCController
from stiffflop_sim.model import generator
from stiffflop_sim.params import DEFAULT
from stiffflop_sim.physics.layout import ArmLayout
from stiffflop_sim.run import RunOptions, Trajectory, replay_tips, run


@pytest.fixture(scope="module")
def delayed():
    """The default arm with a 10 ms dead time: two 5 ms control periods."""
    return generator.build_model(DEFAULT.replace(pneumatic__delay=0.010))


def test_the_model_carries_the_delay_and_the_default_has_none(delayed, scene):
    assert ArmLayout(delayed).transport_delay == 0.010
    assert ArmLayout(scene).transport_delay == 0.0
    assert "pneumatic_delay" not in generator.robot_xml()  # the committed MJCF is unchanged
    assert CCController(delayed).feedback.delay_updates == 2
    assert CCController(scene).feedback.delay_updates == 0


def test_a_command_arrives_two_updates_late_and_the_replay_stays_exact(delayed):
    ctl = CCController(delayed)
    sent = []
    computed = ctl.feedback._delayed

    def spy(read, valve):
        sent.append(valve[0].copy())  # the batch of one's commands
        return computed(read, valve)

    ctl.feedback._delayed = spy
    t = np.array([0.0, 0.2])
    cc = np.tile([[0.06, 0.5, 0.6], [0.06, 0.5, 0.6]], (2, 1, 1))
    record = run(ctl, Trajectory(t, cc), RunOptions(duration=0.2))
    spc = ctl.steps_per_control
    applied = record.ctrl[::spc][:, ctl.layout.chamber_ctrl]  # at each control instant
    assert np.all(applied[:2] == 0.0)  # the valves' state before the run (home: vented)
    assert np.array_equal(applied[2 : len(sent)], np.array(sent)[: len(sent) - 2])
    tips = replay_tips(delayed, record.qpos0, record.qvel0, record.ctrl, record.act0)
    assert np.max(np.abs(tips - record.tip)) == 0.0


def test_a_delay_that_is_not_a_whole_count_of_updates_is_refused():
    from stiffflop_sim.control.feedback import FeedbackLoop

    ctl = CCController(generator.load_model())
    with pytest.raises(ValueError, match="delay_updates=1.5"):
        FeedbackLoop(
            ctl.layout,
            ctl.gains,
            control_period=ctl.control_period,
            max_pressure=ctl.map.max_pressure,
            chamber_lag=np.zeros((2, 3)),
            delay_updates=1.5,
        )

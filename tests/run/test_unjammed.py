"""A run that does not jam steps with the jamming actuators disabled (``opt.disableactuator``),
to the bit the run it would be with them enabled, and says so in its summary."""

import contextlib

import numpy as np

from stiffflop_sim.model.actuators import JAMMING_GROUP
from stiffflop_sim.run import RunOptions, Trajectory, simulate, start, trace, trajectory


def _sweep(ctl, seconds=0.3):
    t, cc = trajectory.demo_trajectory("sweep", n_modules=ctl.layout.n_modules)
    return t * (seconds / t[-1]), cc


def test_an_unjammed_run_is_the_same_to_the_bit_with_the_jamming_group_off(controller, monkeypatch):
    t, cc = _sweep(controller)
    options = RunOptions(settle=0.05)
    seen = []
    real = start.jamming_disabled

    def spy(model, disable):
        seen.append(disable)
        return real(model, disable)

    monkeypatch.setattr(start, "jamming_disabled", spy)
    off = trace(controller, Trajectory(t, cc), options)
    # the group's bit was set during the run and is cleared after it
    assert seen == [True] and controller.model.opt.disableactuator == 0
    assert off.summary["jamming_actuators_disabled"] is True
    monkeypatch.setattr(start, "jamming_disabled", lambda model, disable: contextlib.nullcontext())
    on = trace(controller, Trajectory(t, cc), options)
    np.testing.assert_array_equal(off.tip, on.tip)
    np.testing.assert_array_equal(off.time, on.time)


def test_a_jamming_run_keeps_the_group_and_a_zero_schedule_does_not(controller):
    t, cc = _sweep(controller, 0.1)
    jammed = trace(controller, Trajectory(t, cc, stiffness=np.ones((t.size, 2))), RunOptions())
    assert jammed.summary["jamming_actuators_disabled"] is False
    zero = trace(controller, Trajectory(t, cc, stiffness=np.zeros((t.size, 2))), RunOptions())
    assert zero.summary["jamming_actuators_disabled"] is True


def test_the_context_restores_a_users_own_disable_bits(scene):
    scene.opt.disableactuator = 1 << 1  # a user's own choice stays as it was
    try:
        with simulate.jamming_disabled(scene, True):
            assert scene.opt.disableactuator == (1 << 1) | (1 << JAMMING_GROUP)
        assert scene.opt.disableactuator == 1 << 1
    finally:
        scene.opt.disableactuator = 0

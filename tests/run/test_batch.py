"""``run.batch.trace_batch``: B arms on one ``mujoco.batch.Batch`` with one batched controller
update per control instant give each arm the numbers of its own ``trace``, bit for bit,
whatever the batch around it (its size, order, companions, thread count), and an arm that
fails ends alone."""

import numpy as np
import pytest

from stiffflop_sim.control.feedback import FeedbackLoop
from stiffflop_sim.errors import InfeasibleTargetError, SimulationUnstableError, UserInputError
from stiffflop_sim.run import ControlTrace, RunOptions, Trajectory, trace, trajectory
from stiffflop_sim.run.batch import trace_batch

SECONDS = 0.25


def _family(ctl, n: int, seed: int = 0) -> list[Trajectory]:
    """``n`` different movements: the sweep, cut short and bent about by per-arm offsets."""
    t, cc = trajectory.demo_trajectory("sweep", n_modules=ctl.layout.n_modules)
    t = t * (SECONDS / t[-1])
    rng = np.random.default_rng(seed)
    family = []
    for _ in range(n):
        offset = rng.normal(0.0, [0.002, 0.3, 0.1], size=(1, cc.shape[1], 3))
        family.append(Trajectory(t, cc + offset))
    return family


def _same(a: ControlTrace, b: ControlTrace) -> None:
    np.testing.assert_array_equal(a.time, b.time)
    np.testing.assert_array_equal(a.tip, b.tip)
    for key in ("n_steps", "n_clipped_targets", "saturated_control_updates", "stable"):
        assert a.summary[key] == b.summary[key], key


@pytest.fixture(scope="module")
def family(controller):
    return _family(controller, 5)


@pytest.fixture(scope="module")
def alone(controller, family):
    options = RunOptions(settle=0.05, initial="static")
    return [trace(controller, trajectory, options) for trajectory in family]


@pytest.mark.parametrize("nthread", [1, 2])
def test_every_arm_of_a_batch_is_its_own_trace_to_the_bit(controller, family, alone, nthread):
    options = RunOptions(settle=0.05, initial="static")
    together = trace_batch(controller, family, options, nthread=nthread)
    assert len(together) == len(family)
    for a, b in zip(together, alone, strict=True):
        _same(a, b)
    assert len({a.tip[-1].tobytes() for a in together}) == len(family)  # five movements
    assert sum(a.summary["saturated_control_updates"] for a in together) > 0  # the clip ran


def test_order_and_companions_change_nothing(controller, family, alone):
    options = RunOptions(settle=0.05, initial="static")
    reverse = trace_batch(controller, family[::-1], options, nthread=2)
    for a, b in zip(reverse[::-1], alone, strict=True):
        _same(a, b)
    pair = trace_batch(controller, [family[3], family[1]], options, nthread=1)
    _same(pair[0], alone[3])
    _same(pair[1], alone[1])


def test_arms_of_different_lengths_home_starts_loads_and_jamming_in_one_batch(controller):
    """A batch mixing what a user may run: movements of other durations (their last control
    periods shorter), from home with no settle (the ramp), a tip load, a jamming schedule (its
    actuators on for that arm only)."""
    ctl = controller
    base = _family(ctl, 4, seed=3)
    t = base[0].t
    mixed = [
        base[0],
        Trajectory(t * 0.7, base[1].cc),  # shorter: 0.175 s
        Trajectory(t, base[2].cc, tip_force=np.tile([0.0, 0.05, -0.1], (t.size, 1))),
        Trajectory(t, base[3].cc, stiffness=np.tile([0.8, 0.0], (t.size, 1))),
    ]
    options = RunOptions(initial="home")  # each its own span
    together = trace_batch(ctl, mixed, options, nthread=2)
    for arm, outcome in zip(mixed, together, strict=True):
        _same(outcome, trace(ctl, arm, options))
    assert together[1].time.size < together[0].time.size
    flags = [outcome.summary["jamming_actuators_disabled"] for outcome in together]
    assert flags == [True, True, True, False]


def test_an_arm_that_diverges_ends_alone_and_the_others_run_on(
    controller, family, alone, monkeypatch
):
    """Arm 1 is kicked (qvel 1e9 rad/s) at its 20th update: it goes unstable as its own run
    would, and arms 0 and 2 keep their numbers."""
    options = RunOptions(settle=0.05, initial="static")
    update = FeedbackLoop.update_batch
    movement = []

    def kicked(self, read, refs, n):
        if refs[0] is not None and refs[0].times.size > 20:  # the movement, not the settle
            movement.append(n)
            if n == 20:
                read.qvel[1] = 1e9
        return update(self, read, refs, n)

    monkeypatch.setattr(FeedbackLoop, "update_batch", kicked)
    outcomes = trace_batch(controller, family[:3], options, nthread=2)
    assert isinstance(outcomes[1], SimulationUnstableError)
    spc = controller.steps_per_control
    assert outcomes[1].step == 21 * spc - 1  # the last step of the kicked control period
    _same(outcomes[0], alone[0])
    _same(outcomes[2], alone[2])
    assert movement.count(20) == 1 and max(movement) == alone[0].time.size - 1


def test_an_infeasible_arm_never_starts_and_the_others_run(controller, family, alone):
    """With a tip-shift limit an arm whose targets the projection must move far is refused,
    as its ``trace`` refuses it; the others run as they run alone."""
    options = RunOptions(settle=0.05, initial="static", max_tip_shift=1e-4)
    far = Trajectory(family[0].t, family[0].cc * np.array([1.0, 1.0, 2.0]))  # beta x 2
    outcomes = trace_batch(controller, [family[0], far], options, nthread=1)
    with pytest.raises(InfeasibleTargetError) as alone_far:
        trace(controller, far, options)
    assert isinstance(outcomes[1], InfeasibleTargetError)
    assert str(outcomes[1]) == str(alone_far.value)
    feasible = trace(controller, family[0], options)
    _same(outcomes[0], feasible)


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"trajectories": []}, "at least one trajectory"),
        ({"nthread": 0}, "nthread=0"),
        ({"nthread": 1.5}, "nthread=1.5"),
    ],
)
def test_bad_batches_are_refused_on_one_line(controller, family, arguments, message):
    call = {"trajectories": family[:1], "nthread": 1, **arguments}
    with pytest.raises(UserInputError, match=message):
        trace_batch(controller, call["trajectories"], RunOptions(), nthread=call["nthread"])

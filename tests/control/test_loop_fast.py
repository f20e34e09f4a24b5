"""The run-time loop's shortcuts give the numbers of the plain computation they replace: the
fused command of ``CCController.update``, the one hold of the settle and the static start,
the MjData a controller reuses from run to run, the skipped jamming of an unjammed run, and
the one-product divergence check."""

import mujoco
import numpy as np
import pytest

from stiffflop_sim import errors
from stiffflop_sim.control.controller import CCController
from stiffflop_sim.control.jamming import JamLock
from stiffflop_sim.model import generator as model
from stiffflop_sim.params import DEFAULT
from stiffflop_sim.physics.calibration_files import load_or_identify
from stiffflop_sim.run import RunOptions, Trajectory, record, simulate, start, trajectory

BENT = np.array([[0.055, 0.3, 0.5], [0.055, -1.0, 0.4]])


def _sweep(seconds: float):
    t, cc = trajectory.demo_trajectory("sweep")
    return t * (seconds / t[-1]), cc


@pytest.fixture(scope="module")
def scene():
    """The arm with the ideal actuator (tau_p = 0): these tests check the feedback law itself;
    with a lag the valve gets the lag-compensated command (``FeedbackLoop``), which the lag
    study measures (tests/physics/test_stiffflop_physics.py)."""
    return model.build_model(DEFAULT.replace(pneumatic__tau=0.0))


@pytest.fixture(scope="module")
def controller(scene):
    return CCController(scene)


def test_the_fused_command_is_the_feedback_law_to_round_off(scene, controller):
    """p = p_ff + G (z_tip + z_int + kp e + kd (ds_ref/dt - rate_f)), clipped to [0, p_max],
    from the state before the update and the measurements it takes; e is measured from the
    setpoint s_ref + s_trim (p_ff carries G s_trim)."""
    m, ctl = scene, controller
    t, cc = _sweep(0.5)
    data = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, data, 0)
    mujoco.mj_forward(m, data)
    ctl.reset()
    ref = ctl.prepare(t, cc, 0.5, start=ctl.layout.bending_states(data))
    rng = np.random.default_rng(2)
    g, layout = ctl.gains, ctl.layout
    checked = 0
    for n in range(0, ref.times.size, 7):
        data.qpos[:] = rng.uniform(-0.02, 0.02, m.nq)
        data.qvel[:] = rng.standard_normal(m.nv)
        mujoco.mj_forward(m, data)
        z_tip, z_int = 1e-4 * rng.standard_normal((2, 3 * layout.n_modules))
        loop = ctl.feedback
        loop.z_tip[:], loop.z_int[:] = z_tip.reshape(-1, 3), z_int.reshape(-1, 3)
        rate_f = loop.rate_f.ravel().copy()
        measured = layout.bending_states(data).ravel()
        rate_new = rate_f + loop.blend * (layout.bending_rates(data).ravel() - rate_f)
        setpoint = ref.bending_flat[n] + ref.shape_trim.reshape(ref.times.size, -1)[n]
        err = setpoint + z_tip - measured
        law = ref.p_ff_flat[n] + ref.gain_block[n] @ (
            z_tip + z_int + g.kp * err + g.kd * (ref.rate_flat[n] - rate_new)
        )
        expected = np.clip(law, 0.0, loop.p_max)
        valve = ctl.update(data, ref, n).ravel()
        scale = np.abs(law).max()
        np.testing.assert_allclose(valve, expected, rtol=0, atol=1e-12 * scale)
        np.testing.assert_array_equal(data.ctrl[layout.chamber_ctrl], valve)
        np.testing.assert_allclose(loop.rate_f.ravel(), rate_new, rtol=0, atol=1e-12)
        checked += 1
    assert checked > 10


def test_a_reference_is_read_again_after_a_reset(scene, controller):
    m, ctl = scene, controller
    data = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, data, 0)
    mujoco.mj_forward(m, data)
    ref = ctl.prepare(np.zeros(1), BENT[None], 0.1)
    ctl.reset()
    before = ctl.update(data, ref, 0).copy()
    ref.p_ff[:] += 100.0  # Pa, every chamber: p_ff_flat is a view of it
    ctl.reset()
    after = ctl.update(data, ref, 0)
    inside = (before > 100.0) & (before < ctl.feedback.p_max.reshape(-1, 3) - 100.0)
    assert inside.any()
    np.testing.assert_allclose(after[inside] - before[inside], 100.0, atol=1e-6)


def test_the_static_start_reads_the_settles_hold_as_a_reference_of_its_own(controller):
    """The rest at the first target comes from the settle's hold, the same numbers as a
    one-instant reference of that target."""
    ctl = controller
    full = ctl.prepare(np.zeros(1), BENT[None], 0.3, stiffness=np.array([[0.5, 0.0]]))
    one = ctl.prepare(np.array([2.0]), BENT[None], 0.0)
    assert full.times.size == 61 and one.times.size == 1
    np.testing.assert_array_equal(full.p_ff[0], one.p_ff[0])
    np.testing.assert_array_equal(full.cc[0], one.cc[0])


@pytest.mark.parametrize("initial", ["static", "home"])
def test_a_settled_run_is_the_two_references_run_to_the_bit(scene, controller, initial):
    """The run against its settle written out as before: the static start from a
    one-instant reference, the settle on a hold of its own."""
    m, ctl = scene, controller
    t, cc = np.array([0.0, 0.2]), np.stack([BENT, BENT])
    run = simulate.run(ctl, Trajectory(t, cc), RunOptions(settle=0.2, initial=initial))
    data = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, data, 0)
    mujoco.mj_forward(m, data)
    ctl.reset()
    if initial == "static":
        start.rest_at_first_target(ctl, data, ctl.prepare(t[:1], cc[:1], 0.0))
    home = ctl.layout.bending_states(data) if initial == "home" else None
    hold = ctl.prepare(np.zeros(1), cc[:1], 0.2, start=home, ramp_time=0.1)
    for n in range(int(round(0.2 / ctl.control_period))):
        ctl.update(data, hold, n)
        mujoco.mj_step(m, data, nstep=ctl.steps_per_control)
    np.testing.assert_array_equal(run.qpos0, data.qpos)
    np.testing.assert_array_equal(run.act0, data.act)


def test_a_reused_mjdata_runs_as_a_new_one_even_after_an_unstable_run():
    """The controller's MjData, reset by each run, gives a fresh controller's numbers to the
    bit, also after a run that went unstable (MuJoCo's warnings restart with it)."""
    m = model.load_model()
    cmap = load_or_identify(m)
    ctl = CCController(m, chamber_map=cmap)
    t, cc = _sweep(0.3)
    first = simulate.run(ctl, Trajectory(t, cc), RunOptions(settle=0.05))
    assert ctl.run_data() is ctl.run_data()
    step, integrator = m.opt.timestep, m.opt.integrator
    m.opt.timestep, m.opt.integrator = 0.05, mujoco.mjtIntegrator.mjINT_EULER
    t_static, cc_static = trajectory.demo_trajectory("static")
    with pytest.raises(errors.SimulationUnstableError):
        simulate.run(ctl, Trajectory(t_static, cc_static), RunOptions(duration=2.0))
    m.opt.timestep, m.opt.integrator = step, integrator
    again = simulate.run(ctl, Trajectory(t, cc), RunOptions(settle=0.05))
    fresh = simulate.run(
        CCController(m, chamber_map=cmap), Trajectory(t, cc), RunOptions(settle=0.05)
    )
    for run in (again, fresh):
        assert run.summary["stable"]
        np.testing.assert_array_equal(run.ctrl, first.ctrl)
        np.testing.assert_array_equal(run.qpos, first.qpos)
        np.testing.assert_array_equal(run.tip, first.tip)


def test_an_unjammed_run_skips_the_jamming_and_a_jammed_one_does_not(
    scene, controller, monkeypatch
):
    ctl = controller
    calls = []
    update = JamLock.update

    def counted(self, *args):
        calls.append(1)
        return update(self, *args)

    t, cc = np.array([0.0, 0.1, 0.105, 0.3]), np.stack([BENT] * 4)
    options = RunOptions(settle=0.1, initial="static")
    plain = simulate.run(ctl, Trajectory(t, cc), options)
    monkeypatch.setattr(JamLock, "update", counted)
    zero = simulate.run(ctl, Trajectory(t, cc, stiffness=np.zeros((4, 2))), options)
    assert not calls
    np.testing.assert_array_equal(zero.ctrl, plain.ctrl)
    v = np.array([[0, 0], [0, 0], [1, 0], [1, 0]], dtype=float)
    jammed = simulate.run(ctl, Trajectory(t, cc, stiffness=v), options)
    assert len(calls) == 60  # every update of the movement, none of the unjammed settle
    layout = ctl.layout
    assert jammed.ctrl[-1, layout.jam_gain[0]].min() > 0  # module 1 locked at the end
    assert not jammed.ctrl[:, layout.jam_gain[1]].any()  # module 2 never


@pytest.mark.parametrize(
    "entries",
    [
        {},
        {5: 3.0},
        {5: np.pi},
        {5: np.nextafter(np.pi, 4.0)},
        {7: -np.nextafter(np.pi, 4.0)},
        {0: 0.9, 1: 0.9, 2: 0.9, 3: 0.9, 4: 0.9, 5: 0.9, 6: 0.9, 7: 0.9, 8: 0.9, 9: 0.9, 10: 0.9},
        {3: np.nan},
        {3: np.inf},
        {3: -np.inf},
    ],
)
def test_the_divergence_check_is_the_bound_on_every_joint(scene, controller, entries):
    m, ctl = scene, controller
    data = mujoco.MjData(m)
    qpos = np.full(m.nq, 0.01)
    for index, value in entries.items():
        qpos[index] = value
    data.qpos[:] = qpos
    expected = not (qpos.max() <= np.pi and qpos.min() >= -np.pi)
    assert record.unstable(data, ctl.layout) is expected

"""The control loop's read-outs (``layout.Readout``) against ``ArmLayout``'s, and a controller that
meets a new MjData reads that one."""

import mujoco
import mujoco.batch
import numpy as np

from stiffflop_sim.control.controller import CCController
from stiffflop_sim.model import generator as model
from stiffflop_sim.physics.layout import ArmLayout
from stiffflop_sim.physics.readout import Readout


def test_the_readout_is_the_layouts_read_out_to_round_off():
    m = model.load_model()
    layout = ArmLayout(m)
    data = mujoco.MjData(m)
    read = layout.readout(data)
    rng = np.random.default_rng(0)
    for _ in range(50):
        data.qpos[:] = rng.uniform(-0.3, 0.3, m.nq)
        data.qvel[:] = rng.standard_normal(m.nv)
        data.act[:] = rng.uniform(0, 1e4, m.na)
        mujoco.mj_forward(m, data)
        # measured: 2e-16 (bending, tip), 3e-15 (rates: a matrix-vector product, not a sum)
        # a batch of one: each read-out's row 0
        bending, rates = read.bending()[0], read.rates()[0]
        np.testing.assert_allclose(bending, layout.bending_states(data).ravel(), atol=1e-13)
        np.testing.assert_allclose(rates, layout.bending_rates(data).ravel(), atol=1e-13)
        np.testing.assert_array_equal(read.tip()[0], layout.tip_position(data))
        np.testing.assert_array_equal(read.chamber_pressures()[0], layout.chamber_pressures(data))


def test_an_update_on_another_mjdata_reads_that_one():
    m = model.load_model()
    ctl = CCController(m)
    t = np.array([0.0, 1.0])
    cc = np.tile([[0.055, 0.3, 0.4], [0.055, -1.0, 0.3]], (2, 1, 1))
    ref = ctl.prepare(t, cc, 1.0)
    first, second = mujoco.MjData(m), mujoco.MjData(m)
    second.qpos[:] = 0.05
    for data in (first, second):
        mujoco.mj_forward(m, data)
    ctl.update(first, ref, 0)
    ctl.reset()
    on_second = ctl.update(second, ref, 0).copy()
    fresh = CCController(m, chamber_map=ctl.map)
    np.testing.assert_array_equal(on_second, fresh.update(second, ref, 0))
    # written into the MjData it was given, measured from that one (not the first)
    np.testing.assert_array_equal(second.ctrl[ctl.layout.chamber_ctrl], on_second.ravel())
    assert not np.array_equal(first.ctrl, second.ctrl)


def test_a_batchs_readout_is_each_arms_own_to_the_bit():
    """The rows of a ``mujoco.batch.Batch`` (state rows a stride apart) read as each arm's
    own ``MjData`` does, whatever the batch's size."""
    m = model.load_model()
    layout = ArmLayout(m)
    rng = np.random.default_rng(1)
    states = [
        (rng.uniform(-0.3, 0.3, m.nq), rng.standard_normal(m.nv), rng.uniform(0, 1e4, m.na))
        for _ in range(4)
    ]
    batch = mujoco.batch.Batch(m, len(states), 1)
    batched = Readout.of_batch(layout, batch)
    for b, (qpos, qvel, act) in enumerate(states):
        batched.qpos[b], batched.qvel[b], batched.act[b] = qpos, qvel, act
    batch.forward()
    rows = (batched.bending(), batched.rates(), batched.tip(), batched.chamber_pressures_flat())
    for b, (qpos, qvel, act) in enumerate(states):
        data = mujoco.MjData(m)
        data.qpos[:], data.qvel[:], data.act[:] = qpos, qvel, act
        mujoco.mj_forward(m, data)
        alone = layout.readout(data)
        own = (alone.bending(), alone.rates(), alone.tip(), alone.chamber_pressures_flat())
        for row, value in zip(rows, own, strict=True):
            np.testing.assert_array_equal(row[b], value[0])
    valves = rng.uniform(0, 1e4, (len(states), 3 * layout.n_modules))
    batched.write_valves(valves)
    np.testing.assert_array_equal(batched.ctrl[:, layout.chamber_ctrl], valves)

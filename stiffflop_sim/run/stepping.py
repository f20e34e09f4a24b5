"""The stepping loop of ``simulate.run``: the controller at its rate, the physics in between,
and what it keeps for the record (``record``).

- ``step_recorded``: every physics step from Python, recording the time, the ctrl, the state
  before the step, the contact sensor and the frames of ``record.record_sites`` (for
  ``record.derive_record``, as ``record.RecordedSteps``);
- after every control update, ``record.unstable``.

``simulate.trace`` steps in C between control updates instead, as a batch of one
(``batch.trace_batch``): the same physics, bit for bit.

The frames are copied whole from ``MjData`` at every step (a plain copy) and the record's sites
picked per block of copies (``FRAME_BLOCK``): picking rows by fancy indexing at every step cost
more than the rest of the loop's bookkeeping together.
"""

from __future__ import annotations

import mujoco
import numpy as np

from stiffflop_sim.run.record import bad_state_flags, record_sites, unstable

__all__ = ["FRAME_BLOCK", "step_recorded"]

# Site frames are copied whole (a plain copy of MjData's (nsite, 3) and (nsite, 9) arrays, 0.3 us,
# against 1.4 us for picking the record's rows by fancy indexing) into a block of this many
# copies, from which the rows of the record's sites are picked at once when it is full
FRAME_BLOCK = 256


class _FrameBlock:
    """``site_xpos`` and ``site_xmat`` of ``data`` copied whole, row by row, into a block; its
    ``flush`` moves the rows of ``sites`` into ``xpos`` (N, S, 3) and ``xmat`` (N, S, 9) from
    row ``start`` on.  The loops write ``self.x[k]``, ``self.m[k]`` themselves (no call)."""

    def __init__(self, model, sites: np.ndarray, n_rows: int, size: int):
        self.sites, self.size = sites, size
        self.x, self.m = np.empty((size, model.nsite, 3)), np.empty((size, model.nsite, 9))
        self.xpos = np.empty((n_rows, sites.size, 3))
        self.xmat = np.empty((n_rows, sites.size, 9))

    def flush(self, start: int, count: int) -> None:
        """The first ``count`` rows of the block, as record rows ``start`` on."""
        self.xpos[start : start + count] = self.x[:count, self.sites]
        self.xmat[start : start + count] = self.m[:count, self.sites]


def step_recorded(model, data, ctl, ref, load, n_steps: int, bar):
    """Step the controlled run, recording per physics step the time, the ctrl, the state before
    the step, the contact sensor and the frames of ``record.record_sites``.  Those frames are
    taken from the step's own forward pass, i.e. the kinematics of the state before it (every
    integrator but RK4, whose later stages overwrite them: there they are derived afterwards),
    copied whole per step and picked per block (``FRAME_BLOCK``).
    Returns (arrays, steps done, step that went unstable or None)."""
    layout, spc = ctl.layout, ctl.steps_per_control
    sensor = layout.contact_sensor
    sites = record_sites(layout)
    flags = bad_state_flags(data)
    bad_qpos, bad_qvel, bad_qacc = flags
    capture = model.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4
    qpos_rec = np.empty((n_steps, model.nq))
    contact = np.zeros((n_steps, 3))  # world frame while running; base frame in the record
    # per control update, its time and ctrl, spread over its steps after the loop
    n_ctrl = -(-n_steps // spc)
    starts, ctrl_held = np.empty(n_ctrl), np.empty((n_ctrl, model.nu))
    # MjData hands out a new view on every attribute access: fetched once for the loop
    qpos, site_xpos, site_xmat, ctrl = data.qpos, data.site_xpos, data.site_xmat, data.ctrl
    sensordata, timestep, mj_step = data.sensordata, model.opt.timestep, mujoco.mj_step
    size = spc * max(1, FRAME_BLOCK // spc)  # whole control updates per block
    block = _FrameBlock(model, sites, n_steps, size) if capture else None
    block_x, block_m = (block.x, block.m) if capture else (None, None)
    step, failed_at, first, k = 0, None, 0, 0  # first: the record row of the block's row 0
    plain = capture and sensor is None
    for n in range(n_ctrl):
        chunk = min(spc, n_steps - step)
        ctl.update(data, ref, n)
        if load is not None:
            ctrl[layout.tip_force_ctrl] = load[min(n, load.shape[0] - 1)]
        starts[n], ctrl_held[n] = data.time, ctrl
        if capture and k + chunk > block.size:
            block.flush(first, k)
            first, k = step, 0
        if plain:  # the common case, without the branches
            for row in range(k, k + chunk):
                qpos_rec[step] = qpos
                mj_step(model, data)
                block_x[row] = site_xpos
                block_m[row] = site_xmat
                step += 1
            k += chunk
        else:
            for _ in range(chunk):
                qpos_rec[step] = qpos
                mj_step(model, data)
                if capture:
                    block_x[k] = site_xpos
                    block_m[k] = site_xmat
                    k += 1
                if sensor is not None:  # computed in this step, at the state before it
                    contact[step] = sensordata[sensor]
                step += 1
        # ``record.unstable``'s first, cheap part inline (it runs after every update); the
        # whole check only where that part does not clear the state
        suspect = bad_qpos.number or bad_qvel.number or bad_qacc.number
        if (suspect or not qpos.dot(qpos) <= 9.0) and unstable(data, layout, flags, qpos):
            failed_at = step - 1
            break
        if bar is not None:
            bar.update(chunk)
    if capture:
        block.flush(first, k)
    arrays = {
        "qpos": qpos_rec,
        "contact": contact,
        "xpos": block.xpos if capture else None,
        "xmat": block.xmat if capture else None,
    }
    # step k of update n = k // spc: t_n + k % spc timesteps, the ctrl of update n
    arrays["time"] = (starts[:, None] + timestep * np.arange(spc)).reshape(-1)[:n_steps]
    arrays["ctrl"] = np.repeat(ctrl_held, spc, axis=0)[:n_steps]
    return arrays, step, failed_at

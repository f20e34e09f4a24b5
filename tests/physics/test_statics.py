"""The static gravity pressures: the fast path against a full ``mj_forward`` and a plain
least-squares fit, pose by pose."""

import mujoco
import numpy as np
import pytest

from stiffflop_sim.model import generator as model
from stiffflop_sim.physics.layout import ArmLayout
from stiffflop_sim.physics.statics import Statics, joint_targets


@pytest.fixture(scope="module")
def statics():
    return Statics(model.load_model())


def _random_shapes(layout: ArmLayout, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    k = layout.n_modules
    return np.stack(
        [
            layout.rest_length * rng.uniform(1.0, 1.3, (n, k)),
            rng.uniform(-np.pi, np.pi, (n, k)),
            rng.uniform(0.0, 1.5, (n, k)),
        ],
        axis=-1,
    )


def _forward_fit(statics: Statics, cc: np.ndarray):
    """The fit's matrix, right-hand side and solution from a full ``mj_forward``."""
    m = statics.model
    data = mujoco.MjData(m)
    data.qpos[:] = joint_targets(statics.layout, cc, m.nq)
    mujoco.mj_forward(m, data)
    moment = np.zeros((m.nu, m.nv))
    mujoco.mju_sparse2dense(
        moment, data.actuator_moment, data.moment_rownnz, data.moment_rowadr, data.moment_colind
    )
    weight = statics._weight  # noqa: SLF001
    a_mat = (moment[statics.layout.actuators.ravel()] * weight).T
    b_vec = data.qfrc_bias * weight
    solution, *_ = np.linalg.lstsq(a_mat, b_vec, rcond=None)
    return a_mat, b_vec, solution.reshape(-1, 3)


def test_the_fit_matches_a_full_forward_pass(statics):
    shapes = _random_shapes(statics.layout, 6)
    qpos = joint_targets(statics.layout, shapes, statics.model.nq)
    a_fast, b_fast = statics._gravity_systems(qpos)  # noqa: SLF001
    for n, cc in enumerate(shapes):
        a_mat, b_vec, _ = _forward_fit(statics, cc)
        np.testing.assert_array_equal(b_fast[n], b_vec)  # MuJoCo's own bias stages
        # the fixed tendons' constant moments: round-off only
        assert np.abs(a_fast[n] - a_mat).max() <= 1e-12 * np.abs(a_mat).max()


def test_gravity_pressures_match_the_least_squares_fit(statics):
    shapes = _random_shapes(statics.layout, 20, seed=1)
    fast = statics.gravity_along(shapes)
    for n, cc in enumerate(shapes):
        _, _, reference = _forward_fit(statics, cc)
        np.testing.assert_allclose(fast[n], reference, rtol=0, atol=1e-6)  # Pa
        np.testing.assert_allclose(statics.gravity_pressures(cc), fast[n], rtol=0, atol=1e-9)


def test_a_repeated_target_costs_one_solve_and_gets_the_same_answer(statics, monkeypatch):
    shapes = _random_shapes(statics.layout, 3, seed=2)
    rows = shapes[[0, 1, 1, 1, 2, 0]]
    solved = []
    original = statics._load  # noqa: SLF001  (every pose's gravity load passes through it)

    def counting(qpos):
        solved.append(qpos.shape[0])
        return original(qpos)

    monkeypatch.setattr(statics, "_load", counting)
    out = statics.gravity_along(rows)
    assert sum(solved) == 3
    np.testing.assert_array_equal(out[1], out[3])
    np.testing.assert_array_equal(out[0], out[5])
    np.testing.assert_array_equal(out[2], statics.gravity_along(shapes[1:2])[0])


def test_joint_targets_of_a_stack_are_those_of_each_shape(statics):
    shapes = _random_shapes(statics.layout, 4, seed=3)
    stacked = joint_targets(statics.layout, shapes, statics.model.nq)
    for n, cc in enumerate(shapes):
        np.testing.assert_array_equal(
            stacked[n], joint_targets(statics.layout, cc, statics.model.nq)
        )


def test_the_net_static_force_matches_a_full_forward_pass(statics):
    m = statics.model
    cc = _random_shapes(statics.layout, 1, seed=4)[0]
    q = joint_targets(statics.layout, cc, m.nq)
    pressures = 0.3 * statics.layout.max_pressure
    statics._apply(pressures)  # noqa: SLF001
    fast = statics._net_force(q)  # noqa: SLF001
    data = mujoco.MjData(m)
    data.qpos[:], data.ctrl[:] = q, statics._data.ctrl  # noqa: SLF001
    data.act[:] = statics._data.act  # noqa: SLF001
    mujoco.mj_forward(m, data)
    statics._apply(np.zeros_like(pressures))  # noqa: SLF001
    np.testing.assert_array_equal(fast, data.qfrc_passive + data.qfrc_actuator - data.qfrc_bias)


@pytest.mark.parametrize("arm", ["linear", "neo-hookean", "three modules"])
def test_the_net_force_shortcut_is_a_full_forward_pass_to_the_bit(arm):
    """``_apply`` keeps the actuation of the pressures it holds (the actuation stage alone) and
    ``_net_force`` then takes only the stages of the passive and bias forces: every call must
    still be a full ``mj_forward``'s numbers, on the neo-Hookean arm (tendon springs) and
    three modules."""
    params = {
        "linear": model.DEFAULT,
        "neo-hookean": model.DEFAULT.replace(material__law="neo-hookean"),
        "three modules": model.arm_params(3),
    }[arm]
    m = model.build_model(params)
    statics = Statics(m)
    assert statics._constant_actuation  # noqa: SLF001  (the shortcut is what is tested)
    rng = np.random.default_rng(11)
    data = mujoco.MjData(m)
    for cc in _random_shapes(statics.layout, 3, seed=12):
        statics._apply(rng.uniform(0.0, 0.5, cc.shape) * statics.layout.max_pressure)  # noqa: SLF001
        q0 = joint_targets(statics.layout, cc, m.nq)
        for n in range(4):
            q = q0 + (0.0 if n == 0 else 0.02 * rng.standard_normal(m.nq))
            fast = statics._net_force(q).copy()  # noqa: SLF001
            assert (statics._actuation is not None) == statics._constant_actuation  # noqa: SLF001
            data.qpos[:], data.ctrl[:] = q, statics._data.ctrl  # noqa: SLF001
            data.act[:] = statics._data.act  # noqa: SLF001
            mujoco.mj_forward(m, data)
            full = data.qfrc_passive + data.qfrc_actuator - data.qfrc_bias
            np.testing.assert_array_equal(fast, full)
    statics._apply(np.zeros_like(cc))  # noqa: SLF001
    np.testing.assert_array_equal(statics._actuation, 0.0)  # noqa: SLF001  (none held: none)


def test_the_equilibrium_by_the_diagonal_chord_is_the_full_newton_one(statics, monkeypatch):
    import stiffflop_sim.physics.statics as statics_module

    layout = statics.layout
    for cc in _random_shapes(layout, 3, seed=6):
        cc[:, 0] = np.clip(cc[:, 0], layout.rest_length, None)
        pressures = np.clip(
            np.full((layout.n_modules, 3), 2e4) + statics.gravity_pressures(cc), 0, None
        )
        fast = statics.equilibrium(cc, pressures)
        monkeypatch.setattr(statics_module, "DIAGONAL_CHORD_STEPS", 0)  # the full stiffness
        full = statics.equilibrium(cc, pressures)
        monkeypatch.undo()
        # both meet the 1e-9 rad (m) deflection tolerance: they agree to about that
        assert np.abs(fast - full).max() < 2e-9
        statics._apply(pressures)  # noqa: SLF001  (equilibrium released them)
        force = statics._net_force(fast)  # noqa: SLF001
        statics._apply(np.zeros_like(pressures))  # noqa: SLF001
        scale = statics.model.jnt_stiffness[statics.model.dof_jntid]
        assert np.max(np.abs(force) / scale) < 1e-9


def test_gravity_passes_cover_the_blocks_and_keep_their_routes():
    import stiffflop_sim.physics.statics as statics_module

    block, vectorised = statics_module.GRAVITY_BLOCK, statics_module.VECTORISED_POSES
    for n in (1, 61, 127, 128, block, block + 44, 403, 2 * block + 89, 4 * block + 20, 3000):
        passes = statics_module._passes(n)  # noqa: SLF001
        assert passes[0].start == 0 and passes[-1].stop == n
        assert all(a.stop == b.start for a, b in zip(passes[:-1], passes[1:], strict=True))
        tail = n % block
        # a last block too short to vectorise is computed on its own, as block by block
        if n > block and 0 < tail < vectorised:
            assert passes[-1] == slice(n - tail, n)
        else:
            assert all(p.stop - p.start >= min(n, vectorised) for p in passes)


def test_gravity_in_passes_is_gravity_block_by_block(statics):
    import stiffflop_sim.physics.statics as statics_module

    block = statics_module.GRAVITY_BLOCK
    shapes = _random_shapes(statics.layout, 2 * block + 89, seed=7)  # 601: 512 + 89 poses
    # the blocks run over the distinct rows in their sorted order
    _, first = np.unique(shapes.reshape(shapes.shape[0], -1), axis=0, return_index=True)
    ordered = shapes[first]
    by_block = np.concatenate(
        [statics.gravity_along(ordered[a : a + block]) for a in range(0, ordered.shape[0], block)]
    )
    np.testing.assert_array_equal(statics.gravity_along(shapes)[first], by_block)


def test_distinct_rows_are_numpys_unique():
    from stiffflop_sim.physics.statics import _distinct_sorted

    rng = np.random.default_rng(8)
    for trial in range(30):
        rows = rng.integers(0, 3, (rng.integers(2, 200), 6)).astype(float)  # many repeats
        if trial % 2:
            rows = rng.standard_normal(rows.shape)
            rows[rng.integers(0, rows.shape[0], 5)] = rows[0]
        distinct, inverse = _distinct_sorted(rows)
        expected, expected_inverse = np.unique(rows, axis=0, return_inverse=True)
        np.testing.assert_array_equal(distinct, expected)
        np.testing.assert_array_equal(inverse, expected_inverse.reshape(-1))
        np.testing.assert_array_equal(distinct[inverse], rows)

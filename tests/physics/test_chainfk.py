"""The chain's numpy forward kinematics and gravity load against MuJoCo's own stages, and the
gravity fit through either route: the same numbers to round-off."""

import mujoco
import numpy as np
import pytest

from stiffflop_sim.model import generator as model
from stiffflop_sim.physics import statics
from stiffflop_sim.physics.chainfk import ChainKinematics
from stiffflop_sim.physics.statics import Statics, joint_targets


@pytest.fixture(scope="module")
def arm():
    m = model.load_model()
    return m, Statics(m)


def _shapes(stat: Statics, n: int, seed: int) -> np.ndarray:
    """n random CC targets (n, K, 3) inside the kinematic limits."""
    rng = np.random.default_rng(seed)
    k = stat.layout.n_modules
    length = stat.layout.rest_length * rng.uniform(1.0, 1.3, (n, k))
    return np.stack([length, rng.uniform(-np.pi, np.pi, (n, k)), rng.uniform(0, 1.5, (n, k))], -1)


def test_frames_and_bias_match_mujoco_pose_by_pose(arm):
    m, stat = arm
    sites = np.arange(m.nsite)
    chain = ChainKinematics(m, sites)
    qpos = np.random.default_rng(0).uniform(-0.4, 0.4, (40, m.nq))  # bent out of CC shapes too
    out = chain.frames(qpos)
    data = mujoco.MjData(m)
    for row, q in enumerate(qpos):
        data.qpos[:], data.qvel[:] = q, 0.0
        mujoco.mj_kinematics(m, data)
        mujoco.mj_comPos(m, data)
        mujoco.mj_comVel(m, data)
        bias = np.zeros(m.nv)
        mujoco.mj_rne(m, data, 0, bias)
        # measured: 3e-15 relative (rotation matrices here, quaternions in MuJoCo)
        for name, ref in (
            ("site_xpos", data.site_xpos),
            ("anchor", data.xanchor),
            ("axis", data.xaxis),
            ("bias", bias),
        ):
            assert np.abs(out[name][row] - ref).max() <= 1e-12 * np.abs(ref).max(), name


def test_the_vectorised_gravity_fit_is_the_pose_by_pose_one(arm, monkeypatch):
    m, stat = arm
    n = 2 * statics.VECTORISED_POSES
    cc = _shapes(stat, n, seed=1)
    qpos = joint_targets(stat.layout, cc, m.nq)
    a_vec, b_vec = stat._gravity_systems(qpos)  # noqa: SLF001  numpy route
    vectorised = stat.gravity_along(cc)
    monkeypatch.setattr(statics, "VECTORISED_POSES", n + 1)
    a_one, b_one = stat._gravity_systems(qpos)  # noqa: SLF001  MuJoCo's stages
    by_pose = stat.gravity_along(cc)
    # measured at 256 random shapes: 3.6e-12 (moments, of the largest), 2.7e-15 (bias),
    # 1.7e-11 (pressures: 5e-6 Pa, the largest 3e5 Pa).  The moments are sums of world-frame cross
    # products x_s x f_s (sites ~0.3 m from the origin) that cancel to a result ~1000x smaller,
    # so the two routes' 3e-15 differences in the frames come out ~1000x larger
    assert np.abs(a_vec - a_one).max() <= 1e-11 * np.abs(a_one).max()
    assert np.abs(b_vec - b_one).max() <= 1e-12 * np.abs(b_one).max()
    assert np.abs(vectorised - by_pose).max() <= 1e-10 * np.abs(by_pose).max()


def test_a_pose_gets_the_same_gravity_pressures_in_any_batch(arm):
    # the projection's prefix answers rely on it: a sample's numbers depend on no other sample
    m, stat = arm
    n = statics.VECTORISED_POSES + 8
    cc = _shapes(stat, n, seed=2)
    whole = stat.gravity_along(cc)
    np.testing.assert_array_equal(whole[: n - 5], stat.gravity_along(cc[: n - 5]))
    np.testing.assert_array_equal(whole[3:], stat.gravity_along(cc[3:]))

"""The chambers' tendons: fixed (the default) against spatial, and both against MuJoCo."""

import math

import mujoco
import numpy as np
import pytest

from stiffflop_sim.model import generator as model
from stiffflop_sim.params import DEFAULT
from stiffflop_sim.physics.layout import ArmLayout
from stiffflop_sim.physics.statics import Statics, joint_targets


def _moment(m: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """mj_forward's actuator_moment (nu, nv) at ``qpos``, dense."""
    data = mujoco.MjData(m)
    data.qpos[:] = qpos
    mujoco.mj_forward(m, data)
    moment = np.zeros((m.nu, m.nv))
    mujoco.mju_sparse2dense(
        moment, data.actuator_moment, data.moment_rownnz, data.moment_rowadr, data.moment_colind
    )
    return moment[ArmLayout(m).actuators.ravel()]


@pytest.fixture(scope="module")
def arms():
    return model.load_model(), model.build_model(DEFAULT.replace(sim__chamber_tendon="spatial"))


def test_the_default_chambers_are_fixed_tendons_with_constant_moment_arms(arms):
    fixed, _ = arms
    assert np.all(fixed.wrap_type == mujoco.mjtWrap.mjWRAP_JOINT)
    layout = ArmLayout(fixed)
    cc = np.array([[0.06, 0.4, 1.8], [0.07, -2.0, 1.2]])
    bent = _moment(fixed, joint_targets(layout, cc, fixed.nq))
    np.testing.assert_array_equal(bent, _moment(fixed, np.zeros(fixed.nq)))
    # about every bend_x hinge the arm is d sin(theta_k), about every bend_y -d cos(theta_k),
    # times the chamber area (to the MJCF's 6 digits); 1 x the area along every slide
    mod = DEFAULT.module
    area = fixed.actuator_gear[layout.actuators.ravel(), 0]  # the area, as the MJCF writes it
    for j in range(fixed.njnt):
        name, dof = fixed.joint(j).name, fixed.jnt_dofadr[j]
        module = int(name[1]) - 1
        for k, theta in enumerate(mod.chamber_angles):
            arm = {
                "axial": 1.0,
                "bend_x": mod.chamber_offset * math.sin(theta),
                "bend_y": -mod.chamber_offset * math.cos(theta),
            }[name.split("_", 2)[2]]
            np.testing.assert_allclose(
                bent[3 * module + k, dof], arm * area[3 * module + k], rtol=1e-5, atol=1e-20
            )
            assert np.all(bent[3 * (1 - module) + k, dof] == 0.0)  # the other module's chambers


def test_fixed_and_spatial_tendons_agree_to_first_order(arms):
    fixed, spatial = arms
    np.testing.assert_allclose(
        _moment(fixed, np.zeros(fixed.nq)), _moment(spatial, np.zeros(spatial.nq)), atol=1e-18
    )


def test_a_spatial_chamber_on_the_inside_of_a_bend_folds_its_moment_arm(arms):
    # why the default is fixed: a spatial tendon's segment across a joint is 2 h long (h the
    # site gap, 0.05 l), so once the inner chamber's side closes by d phi > 2 h its chord
    # turns over and its pressure bends the module further instead of straightening it
    fixed, spatial = arms
    layout = ArmLayout(spatial)
    seg = DEFAULT.module.rest_length / DEFAULT.sim.segments_per_module
    folds = 2 * 0.05 * seg / DEFAULT.module.chamber_offset  # rad per joint
    for phi, flipped in ((0.5 * folds, False), (2.0 * folds, True)):
        cc = np.array([[0.05, -np.pi / 2, phi * DEFAULT.sim.segments_per_module], [0.05, 0, 0]])
        q = joint_targets(layout, cc, spatial.nq)
        dof = spatial.jnt_dofadr[spatial.joint("m1_j5_bend_x").id]
        inner = 2  # chamber 2 (theta = 240 deg) is on the inside of this bend about +x
        arm_fixed = _moment(fixed, q)[inner, dof]
        arm_spatial = _moment(spatial, q)[inner, dof]
        assert arm_fixed < 0
        assert (arm_spatial > 0) == flipped


def test_the_spatial_moments_by_the_chain_rule_match_mujoco(arms):
    _, spatial = arms
    statics = Statics(spatial)
    rng = np.random.default_rng(5)
    k = statics.layout.n_modules
    shapes = np.stack(
        [
            0.05 * rng.uniform(1.0, 1.3, (4, k)),
            rng.uniform(-3, 3, (4, k)),
            rng.uniform(0, 1.5, (4, k)),
        ],
        axis=-1,
    )
    qpos = joint_targets(statics.layout, shapes, spatial.nq)
    a_mat, _ = statics._gravity_systems(qpos)  # noqa: SLF001
    weight = statics._weight  # noqa: SLF001
    for n in range(qpos.shape[0]):
        reference = (_moment(spatial, qpos[n]) * weight).T
        # chain-rule moments: round-off only (measured 1.5e-14 relative)
        assert np.abs(a_mat[n] - reference).max() <= 1e-12 * np.abs(reference).max()

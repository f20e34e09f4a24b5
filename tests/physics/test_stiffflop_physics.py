"""The STIFF-FLOP's own physics: jamming, pneumatic lag, tip loads and contact with tissue.

Each figure is asserted against the model's own documented number: the joints' jamming factor
j(v) = 1 + (1 + g)(k(v) - 1), k(v) = 1 + (k_max - 1) v (``params.JammingParams``), the lock
1 - 1/j, the lag's tau_p (``params.PneumaticParams``), and
the tissue's flat-punch stiffness (``params.TissueParams``).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from stiffflop_sim import cli
from stiffflop_sim.control.controller import CCController
from stiffflop_sim.model import generator as model
from stiffflop_sim.params import DEFAULT
from stiffflop_sim.probes import arm as probes
from stiffflop_sim.run import RunOptions, Trajectory, run, trajectory
from stiffflop_sim.run import record as record_module

STRAIGHT = np.array([[0.06, 0.0, 0.0], [0.06, 0.0, 0.0]])
BENT = np.array([[0.062, 0.4, 0.6], [0.066, 2.1, 0.8]])
JAM = DEFAULT.jamming


@pytest.fixture(scope="module")
def held(scene):
    return {
        name: probes.hold_pose(scene, cc) for name, cc in (("straight", STRAIGHT), ("bent", BENT))
    }


def _deflection(scene, pose, ratio, gravity=False, force=(0.05, 0.0, 0.0)):
    return np.linalg.norm(
        probes.tip_deflection(scene, pose, np.array(force), ratio, gravity=gravity)
    )


@pytest.mark.parametrize("v", [0.5, 1.0])
def test_jamming_divides_the_tip_deflection_by_the_joints_factor_with_gravity_off(scene, held, v):
    """Straight arm, gravity off, pressures held: nothing but the joints holds the tip, so the
    deflection ratio is the joints' factor j(v) within 5 % (measured 2.24 at j = 2.26 and 3.49
    at j = 3.52)."""
    j = JAM.joint_ratio(v)
    soft = _deflection(scene, held["straight"], 1.0)
    stiff = _deflection(scene, held["straight"], JAM.stiffness_ratio(v))
    assert soft / stiff == pytest.approx(j, rel=0.05)


def test_a_preloaded_pose_jams_its_elastic_stiffness_only(scene, held):
    """Bent by its chambers, part of the arm's stiffness is the pre-load's geometric stiffness,
    which does not jam: ratio(j) = (j + g) / (1 + g).  g from v = 0.5 predicts v = 1 to 1 %."""
    pose = held["bent"]
    soft, half, full = (_deflection(scene, pose, JAM.stiffness_ratio(v)) for v in (0, 0.5, 1))
    j_half, j_full = JAM.joint_ratio(0.5), JAM.joint_ratio(1.0)
    g = (j_half - soft / half) / (soft / half - 1.0)
    assert 0.0 < g < 0.5  # measured 0.15: mostly elastic
    assert soft / full == pytest.approx((j_full + g) / (1.0 + g), rel=0.01)


def test_deflection_is_linear_in_the_load_at_small_forces(scene, held):
    small = _deflection(scene, held["straight"], 1.0, force=(0.01, 0, 0))
    larger = _deflection(scene, held["straight"], 1.0, force=(0.02, 0, 0))
    assert larger / small == pytest.approx(2.0, rel=0.02)


@pytest.mark.parametrize("module", [0, 1])
def test_a_jammed_module_keeps_one_minus_one_over_j_of_its_bend(scene, held, module):
    """Released, the module's chambers no longer hold the bend; its jammed joints (factor j)
    keep 1 - 1/j of it, gravity off (a linear chain locked at q_L)."""
    kept = probes.shape_lock(scene, held["bent"], module, JAM.k_max)
    assert kept == pytest.approx(1.0 - 1.0 / JAM.joint_ratio(1.0), rel=0.01)


def test_engaging_full_jamming_at_rest_moves_the_tip_less_than_0_05_mm(scene):
    t = np.array([0.0, 0.5, 0.505, 2.0])
    cc = np.stack([BENT] * 4)
    v = np.array([[0, 0], [0, 0], [1, 1], [1, 1]], dtype=float)
    record = run(CCController(scene), Trajectory(t, cc, stiffness=v), RunOptions(settle=2.0))
    start = np.searchsorted(record.time, 0.5)
    moved = np.linalg.norm(record.tip[start:] - record.tip[start], axis=-1).max()
    assert moved < 5e-5  # m; measured 0.0003 mm
    np.testing.assert_array_equal(record.stiffness[-1], [1.0, 1.0])
    assert record.ctrl[-1, 6:-3].any()  # the jamming inputs were applied


def test_a_jammed_arm_does_not_wind_up_against_its_lock(scene):
    """Jammed, the arm is asked to bend 0.5 rad further than its chambers can push it; its
    integrators hold still, so once released it goes to the target without a wound-up kick
    (integrating against the lock, the tip swung from 21 mm to 50 mm away after the release)."""
    t = np.array([0.0, 0.5, 1.0, 2.0, 2.005, 4.0])
    moved = BENT.copy()
    moved[:, 2] += 0.5
    moved[:, 0] += 0.004
    cc = np.stack([BENT, BENT, moved, moved, moved, moved])
    v = np.array([[1, 1]] * 4 + [[0, 0]] * 2, dtype=float)
    record = run(CCController(scene), Trajectory(t, cc, stiffness=v), RunOptions(settle=1.0))
    err = np.linalg.norm(record.tip - record.tip_target, axis=-1)
    released = np.searchsorted(record.time, 2.005)
    assert err[released] > 0.01  # m: jammed and saturated, it did not follow (measured 21 mm)
    assert err[released:].max() <= err[released] + 1e-3  # no runaway after the release
    assert err[-1] < 5e-5  # m: on the target 2 s later (measured 0.005 mm)


def test_a_chamber_force_reaches_63_percent_after_tau_p():
    tau = 0.05
    lagged = model.build_model(DEFAULT.replace(pneumatic__tau=tau))
    t, force = probes.chamber_step(lagged, 1.0e5)
    t63 = t[np.argmax(force >= (1.0 - np.exp(-1.0)) * force[-1])]
    assert t63 == pytest.approx(tau, rel=0.05)


def test_the_ideal_actuator_has_no_lag():
    ideal = model.build_model(DEFAULT.replace(pneumatic__tau=0.0))
    t, force = probes.chamber_step(ideal, 1.0e5, seconds=0.01)
    assert force[0] == pytest.approx(force[-1])  # full force from the first step


@pytest.fixture(scope="module")
def lagged_sweep():
    lagged = model.build_model(DEFAULT.replace(pneumatic__tau=0.05))
    t, cc = trajectory.demo_trajectory("sweep")
    return lagged, run(CCController(lagged), Trajectory(t, cc), RunOptions(settle=1.0))


def test_the_controller_compensates_the_lag_on_the_dynamic_sweep(lagged_sweep):
    _, record = lagged_sweep
    assert record.summary["tip_error_mm"]["rms"] <= 1.0  # measured 0.68 mm at tau_p = 50 ms
    assert record.summary["pneumatic_tau_s"] == 0.05


def test_a_lagged_run_replays_from_its_state_and_ctrl(lagged_sweep):
    lagged, record = lagged_sweep
    assert np.any(record.act0 > 0)  # the settled pressures: part of the state
    tips = record_module.replay_tips(lagged, record.qpos0, record.qvel0, record.ctrl, record.act0)
    np.testing.assert_array_equal(tips, record.tip)


def test_a_tip_load_is_recorded_and_replayed(scene):
    t = np.array([0.0, 0.5, 1.0])
    cc = np.stack([STRAIGHT] * 3)
    load = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.1, 0.0, 0.0]])
    loaded = Trajectory(t, cc, tip_force=load)
    record = run(CCController(scene), loaded, RunOptions(settle=0.5))
    np.testing.assert_allclose(record.tip_force[-1], [0.1, 0.0, 0.0])
    tips = record_module.replay_tips(scene, record.qpos0, record.qvel0, record.ctrl, record.act0)
    np.testing.assert_array_equal(tips, record.tip)
    # the controller holds the target against it
    assert np.linalg.norm(record.tip[-1] - record.tip_target[-1]) < 1e-3


@pytest.fixture(scope="module")
def press():
    tissue = model.load_model(model.scene_path("tissue"))
    t, cc = trajectory.demo_trajectory("press")
    return tissue, run(CCController(tissue), Trajectory(t, cc), RunOptions(settle=0.5))


def test_the_recorded_contact_force_is_what_mujoco_contacts_give_in_replay(press):
    tissue, record = press
    data = mujoco.MjData(tissue)
    data.qpos[:], data.qvel[:], data.act[:] = record.qpos0, record.qvel0, record.act0
    body = mujoco.mj_name2id(tissue, mujoco.mjtObj.mjOBJ_BODY, "tissue")
    base = mujoco.mj_name2id(tissue, mujoco.mjtObj.mjOBJ_SITE, "base")
    checked = 0
    for k, u in enumerate(record.ctrl):
        data.ctrl[:] = u
        mujoco.mj_step(tissue, data)  # its contacts: those of the state before the step
        if k % 250:
            continue
        total = np.zeros(3)
        for c in range(data.ncon):
            contact, force = data.contact[c], np.zeros(6)
            mujoco.mj_contactForce(tissue, data, c, force)
            on_geom2 = contact.frame.reshape(3, 3).T @ force[:3]  # geom1 pushes geom2 along n
            on_arm = -on_geom2 if tissue.geom_bodyid[contact.geom2] == body else on_geom2
            total += on_arm
        expected = total @ data.site_xmat[base].reshape(3, 3)
        np.testing.assert_allclose(record.contact_force[k], expected, atol=1e-9)
        checked += data.ncon > 0
    assert checked >= 4  # contact during the press and the hold


def test_at_rest_the_contact_force_balances_the_tissue_spring(press):
    tissue, record = press
    joint = mujoco.mj_name2id(tissue, mujoco.mjtObj.mjOBJ_JOINT, "tissue_z")
    spring = -tissue.jnt_stiffness[joint] * record.qpos[-1, tissue.jnt_qposadr[joint]]  # N, up
    k = DEFAULT.tissue.contact_stiffness(DEFAULT.module.outer_radius)
    assert tissue.jnt_stiffness[joint] == pytest.approx(k, rel=1e-6)
    # base z points down: the tissue pushes the arm up, along -z of the base
    assert -record.contact_force[-1, 2] == pytest.approx(spring, rel=0.01)
    assert np.abs(record.contact_force[-1, :2]).max() < 0.02 * spring  # a normal press
    assert 1.0 < spring < 2.5  # N; measured 1.41 N for the 4 mm asked


def test_the_press_holds_its_target_against_the_tissue(press):
    _, record = press
    assert np.linalg.norm(record.tip[-1] - record.tip_target[-1]) < 5e-4  # m; measured 0.3 mm


def _run_cli(tmp_path, capsys, *args) -> tuple[int, str]:
    code = cli.main(["simulate", *args, "--out", str(tmp_path / "run")])
    return code, capsys.readouterr().err


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("stiffness", np.array([[0.0, 0.0], [1.5, 0.0]]), "outside \\[0, 1\\]"),
        ("tip_force", np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]]), "must be finite"),
    ],
)
def test_bad_new_keys_end_with_one_line(tmp_path, capsys, key, value, message):
    path = tmp_path / "traj.npz"
    trajectory.save_trajectory(path, np.array([0.0, 1.0]), np.stack([STRAIGHT] * 2), **{key: value})
    code, err = _run_cli(tmp_path, capsys, str(path))
    assert code == 2 and err.count("\n") == 1
    assert pytest.importorskip("re").search(message, err)


def test_an_unknown_scene_ends_with_one_line(tmp_path, capsys):
    code, err = _run_cli(tmp_path, capsys, "--demo", "static", "--scene", "abdomen")
    assert code == 2 and "unknown scene 'abdomen'" in err and err.count("\n") == 1


def test_model_describe_gives_each_parameter_its_source(described_default):
    described = described_default
    assert described["jamming.k_max"]["value"] == JAM.k_max
    assert "Ranzani" in described["jamming.k_max"]["source"]
    assert described["pneumatic.tau"]["value"] == DEFAULT.pneumatic.tau
    assert described["pneumatic.tau"]["unit"] == "s"
    assert "Samur" in described["tissue.youngs_modulus"]["source"]
    missing = [
        name
        for name, entry in described.items()
        if name not in ("derived", "workspace") and not entry["source"]
    ]
    assert missing == []

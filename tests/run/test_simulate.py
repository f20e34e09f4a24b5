"""Headless runs: the record, its replay in plain MuJoCo, determinism, bad input."""

import json

import mujoco
import numpy as np
import pytest

from stiffflop_sim import errors
from stiffflop_sim.control.controller import CCController
from stiffflop_sim.model import generator as model
from stiffflop_sim.model import resources
from stiffflop_sim.physics.calibration_files import load_or_identify
from stiffflop_sim.run import RunOptions, Trajectory, run, trajectory
from stiffflop_sim.run import record as record_module


@pytest.fixture(scope="module")
def circle_record(scene):
    t, cc = trajectory.demo_trajectory("circle")
    options = RunOptions(duration=0.6, model_file=resources.SCENE_XML)
    return run(CCController(scene), Trajectory(t, cc), options)


def test_record_has_documented_keys_and_shapes(circle_record, scene, tmp_path):
    circle_record.save(tmp_path)
    with np.load(tmp_path / "run.npz") as run:
        n = run["time"].shape[0]
        assert n == round(0.6 / scene.opt.timestep)  # one row per physics step
        assert run["ctrl"].shape == (n, scene.nu)
        assert run["tip"].shape == run["tip_target"].shape == (n, 3)
        assert run["cc_measured"].shape == (n, 2, 3)
        assert run["qpos0"].shape == (scene.nq,) and run["qvel0"].shape == (scene.nv,)
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key in ("rms", "max", "final"):
        assert np.isfinite(summary["tip_error_mm"][key])
    assert summary["timestep_s"] == scene.opt.timestep
    assert len(summary["model_sha256"]) == 64
    assert summary["real_time_factor"] > 0 and summary["wall_time_s"] > 0
    # the circle demo is feasible throughout: nothing moved, so the tip did not move either
    assert summary["n_clipped_targets"] == 0 and summary["projection_tip_shift_mm"] < 1e-9


def test_ctrl_respects_ctrlrange(circle_record, scene):
    lo, hi = scene.actuator_ctrlrange.T
    assert np.all(circle_record.ctrl >= lo) and np.all(circle_record.ctrl <= hi)


def test_replaying_ctrl_in_plain_mujoco_reproduces_the_tip(circle_record):
    plain = mujoco.MjModel.from_xml_path(str(resources.SCENE_XML))
    tips = record_module.replay_tips(
        plain, circle_record.qpos0, circle_record.qvel0, circle_record.ctrl
    )
    np.testing.assert_allclose(tips, circle_record.tip, atol=1e-12)


def test_same_inputs_give_identical_runs(scene):
    t, cc = trajectory.demo_trajectory("static")
    a = run(CCController(scene), Trajectory(t, cc), RunOptions(duration=0.3))
    b = run(CCController(scene), Trajectory(t, cc), RunOptions(duration=0.3))
    np.testing.assert_array_equal(a.ctrl, b.ctrl)
    np.testing.assert_array_equal(a.qpos, b.qpos)


def test_measured_state_follows_a_static_target(scene):
    t, cc = trajectory.demo_trajectory("static")
    rec = run(CCController(scene), Trajectory(t, cc), RunOptions(duration=1.5))
    # module states stay within the tip loop's bounded trim (2 mm, 0.1 rad) of the target
    diff = np.abs(rec.cc_measured[-1] - rec.cc_target[-1])
    assert np.all(diff[:, 0] < 3e-3) and np.all(diff[:, 1:] < 0.1), diff
    assert np.linalg.norm(rec.tip[-1] - rec.tip_target[-1]) < 5e-4


def test_unstable_simulation_raises_with_partial_record(scene):
    unstable = model.load_model()
    unstable.opt.timestep = 0.05  # far beyond the stable step of the stiff chain
    unstable.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    t, cc = trajectory.demo_trajectory("static")
    ctl = CCController(unstable, chamber_map=load_or_identify(scene))
    with pytest.raises(errors.SimulationUnstableError, match="unstable at step") as info:
        run(ctl, Trajectory(t, cc), RunOptions(duration=2.0))
    assert info.value.record is not None
    assert 0 < info.value.record.time.size < 40
    assert info.value.record.summary["stable"] is False


@pytest.mark.parametrize(
    "arrays,match",
    [
        ({"t": np.arange(3.0)}, "lacks key"),
        ({"t": np.arange(3.0), "cc": np.zeros((3, 2))}, "shape"),
        ({"t": np.array([0.0, 1.0]), "cc": np.full((2, 2, 3), np.inf)}, "non-finite"),
        ({"t": np.array([1.0, 0.0]), "cc": np.full((2, 2, 3), 0.07)}, "increase"),
    ],
)
def test_bad_trajectory_files_are_rejected(tmp_path, arrays, match):
    path = tmp_path / "traj.npz"
    np.savez(path, **arrays)
    with pytest.raises(ValueError, match=match):
        trajectory.load_trajectory(path, n_modules=2)


def test_missing_and_corrupt_trajectory_files_are_rejected(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        trajectory.load_trajectory(tmp_path / "nope.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match="not a readable"):
        trajectory.load_trajectory(bad)


def test_trajectory_round_trip(tmp_path):
    t, cc = trajectory.demo_trajectory("sweep")
    trajectory.save_trajectory(tmp_path / "sweep.npz", t, cc)
    t2, cc2 = trajectory.load_trajectory(tmp_path / "sweep.npz", n_modules=2)
    np.testing.assert_array_equal(t, t2)
    np.testing.assert_array_equal(cc, cc2)


def test_negative_duration_is_rejected():
    with pytest.raises(ValueError, match="duration"):
        RunOptions(duration=-1.0)


def test_run_options_are_keyword_only_and_frozen():
    with pytest.raises(TypeError):
        RunOptions(1.0)
    with pytest.raises(AttributeError):
        RunOptions().settle = 1.0


def test_a_run_leaves_the_prepared_references_as_they_were(scene):
    """A run from home under a jamming schedule unjams the reference's first instants (during
    the ramp, and the settle's hold throughout) on copies: what ``prepare`` returned is not
    edited (the controller's loop binds a reference by identity)."""
    ctl = CCController(scene)
    prepared = []

    def prepare(*args, **kwargs):
        ref = CCController.prepare(ctl, *args, **kwargs)
        prepared.append((ref, ref.stiffness.copy()))
        return ref

    ctl.prepare = prepare
    t, cc = trajectory.demo_trajectory("static")
    for settle in (0.0, 0.2):
        prepared.clear()
        jammed = Trajectory(t, cc, stiffness=np.ones((t.size, 2)))
        record = run(ctl, jammed, RunOptions(duration=0.7, settle=settle))
        assert len(prepared) == (2 if settle else 1)
        for ref, stiffness in prepared:
            np.testing.assert_array_equal(ref.stiffness, stiffness)
            assert stiffness.any()
        if not settle:  # the record shows the unjammed ramp all the same
            assert record.stiffness[0].max() == 0.0 and record.stiffness[-1].min() == 1.0

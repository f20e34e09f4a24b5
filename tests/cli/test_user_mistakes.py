"""What a newcomer gets wrong: unit mistakes, the real workspace, one-sample trajectories."""

from __future__ import annotations

import json

import numpy as np
import pytest

from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.rollouts.evaluators import PhysicsEvaluator, evaluate_policy
from stiffflop_sim import cli
from stiffflop_sim.control.controller import CCController
from stiffflop_sim.kinematics import limits
from stiffflop_sim.model import generator as model
from stiffflop_sim.params import DEFAULT
from stiffflop_sim.run import RunOptions, Trajectory, run, trajectory

L0 = DEFAULT.module.rest_length


def _simulate(tmp_path, capsys, cc, *extra, t=(0.0, 1.0)):
    path = tmp_path / "traj.npz"
    trajectory.save_trajectory(path, np.asarray(t), np.asarray(cc, float))
    code = cli.main(["simulate", str(path), "--out", str(tmp_path / "run"), *extra])
    return code, capsys.readouterr()


@pytest.mark.parametrize(
    ("row", "message"),
    [
        ([60.0, 0.0, 0.3], "lengths are in metres \\(millimetres\\?\\)"),  # L in mm
        ([0.06, 0.0, 30.0], "angles are in radians \\(degrees\\?\\)"),  # beta in degrees
        ([0.03, 0.0, 0.3], "below the rest length"),
    ],
)
def test_unit_mistakes_are_refused_before_anything_runs(tmp_path, capsys, row, message):
    code, out = _simulate(tmp_path, capsys, np.tile(row, (2, 2, 1)))
    assert code == 2 and out.err.count("\n") == 1
    assert pytest.importorskip("re").search(message, out.err)
    assert not (tmp_path / "run").exists()  # nothing written


def test_a_projection_that_moves_the_tip_far_is_an_error_naming_the_samples(tmp_path, capsys):
    far = np.tile([0.09, 0.0, 2.0], (2, 2, 1))  # inside 2 L0 and pi, far outside the band
    code, out = _simulate(tmp_path, capsys, far)
    assert code == 2 and "--max-tip-shift" in out.err and "sample 0" in out.err
    code, out = _simulate(tmp_path, capsys, far, "--max-tip-shift", "inf", "--duration", "0.05")
    assert code == 0, out.err


def test_the_rest_length_itself_is_inside_the_kinematic_limits():
    calibrated = CCController(model.load_model()).map.rest_length  # the XML's six digits
    assert np.all(calibrated > L0)  # 0.05000003 m: a 1e-9 slack refused L = L0
    limits.check_cc(np.array([[[L0, 0.0, 0.0]] * 2]), rest_length=calibrated)  # no error


def test_summary_lists_the_moved_samples(tmp_path, capsys):
    cc = np.tile([0.0667, 0.0, 1.5], (3, 2, 1))  # a little beyond the band at this length
    args = ("--duration", "0.05", "--max-tip-shift", "inf")
    code, out = _simulate(tmp_path, capsys, cc, *args, t=(0.0, 0.5, 1.0))
    assert code == 0, out.err
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    moved = summary["moved_targets"]
    assert [m["sample"] for m in moved] == [0, 1, 2]
    assert all(m["modules"] and m["tip_shift_mm"] >= 0 for m in moved)


@pytest.mark.parametrize("extra", [(), ("--settle", "1")])
def test_a_single_sample_without_a_duration_ends_with_one_line(tmp_path, capsys, extra):
    code, out = _simulate(tmp_path, capsys, np.tile([0.06, 0.0, 0.3], (1, 2, 1)), *extra, t=(0.0,))
    assert code == 2 and "needs a duration" in out.err and out.err.count("\n") == 1


def test_model_describe_states_the_real_workspace(described_default):
    workspace = described_default["workspace"]
    assert workspace["pressure_band_Pa"]["value"] == [10e3, 190e3]
    low, high = np.array(workspace["length_range_straight_m"]["value"]).T
    np.testing.assert_allclose(low, 0.052, atol=2e-5)  # 10 kPa in all three: 2 mm longer
    np.testing.assert_allclose(high, 0.088, atol=2e-5)
    assert 1.0 < workspace["largest_bend_all_directions_rad"]["value"] < 2.0


def test_a_rollout_records_from_rest_at_its_first_target():
    demo = task.demonstration()
    rollout = evaluate_policy(
        demo.policy, demo.decoder, PhysicsEvaluator(demo.goal, ExperimentConfig())
    )
    record = rollout.record
    assert np.linalg.norm(record.tip[0] - record.tip_target[0]) < 5e-4  # m; measured 0.27 mm
    speed = np.linalg.norm(record.tip[1] - record.tip[0]) / 1e-3
    assert speed < 5e-3  # m/s; measured 1.1 mm/s (41 mm/s and 15 mm away from home)
    assert record.summary["initial"] == "static"


def test_a_bad_max_tip_shift_is_refused(tmp_path, capsys):
    code, out = _simulate(
        tmp_path, capsys, np.tile([0.06, 0.0, 0.3], (2, 2, 1)), "--max-tip-shift", "nan"
    )
    assert code == 2 and "--max-tip-shift nan mm" in out.err


def test_a_video_size_the_scene_cannot_render_is_refused_before_simulating(tmp_path, capsys):
    code = cli.main(
        ["simulate", "--demo", "static", "--video", "--width", "641", "--out", str(tmp_path / "r")]
    )
    assert code == 2 and "641" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_a_schedule_jammed_from_the_start_locks_at_the_first_target_not_at_home():
    scene = model.load_model()
    t, cc = trajectory.demo_trajectory("static")
    jammed = Trajectory(t, cc, stiffness=np.ones((2, 2)))
    record = run(CCController(scene), jammed, RunOptions(settle=1.0))
    # locked straight at home the tip would stay 81 mm from the target; it locks where the
    # settle left it (measured 0.32 mm away, as unjammed at the same instant)
    assert np.linalg.norm(record.tip[-1] - record.tip_target[-1]) < 5e-4


def test_after_a_resume_the_best_rollout_is_only_one_that_beats_the_record():
    from stiffflop_learning.experiment.rollouts.evaluators import failed
    from stiffflop_learning.experiment.search.history import History

    history = History(36)
    good = failed("", 51)
    good.reward = 0.9
    history.add(np.zeros(36), good)
    restored = History(36)
    restored.load_json(history.to_json())
    worse = failed("", 51)
    worse.reward = 0.5
    restored.add(np.ones(36), worse)
    assert restored.best is None  # the record's best (rollout 0) was not kept: re-evaluate it
    better = failed("", 51)
    better.reward = 0.95
    restored.add(np.ones(36), better)
    assert restored.best is better and restored.best_index == 2

"""The user's own recording as the demonstration (``ExperimentConfig.demo``): a file written by
``save_recording`` runs end to end; each class of bad recording is one UserInputError before
anything is written; config.json records the file and its hash, and a resume refuses a change."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from stiffflop_learning import octopus, pipeline
from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.runner import ReproduceOptions, reproduce
from stiffflop_sim.errors import UserInputError

SHORT = {"evaluator": "kinematic", "iterations": 2, "n_initial": 4, "n_best": 3}


def run(out, config, **kwargs) -> dict:
    plain = {"workers": 1, "video": None, "progress": False}
    return reproduce(config, out, ReproduceOptions(**{**plain, **kwargs}))


def _other_reach() -> np.ndarray:
    """A recording unlike the built-in one: 60 frames of 40 points of a longer, noisy arm."""
    return octopus.generate_reach(40, 60, noise_std=5e-4, seed=3, arm_length=0.3)


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> bytes:
    """The bytes of ``_other_reach`` written by ``save_recording`` (once: an .npz holds the
    time it was written, and the demonstration is cached by the file's content)."""
    path = octopus.save_recording(tmp_path_factory.mktemp("rec") / "arm.npz", _other_reach())
    return path.read_bytes()


def test_builtin_motion_names_the_octopus_reach():
    assert set(pipeline.BUILTIN_MOTIONS) == {"octopus"}
    config = ExperimentConfig()
    assert config.demo == "octopus" and config.demo_sha256 is None
    np.testing.assert_array_equal(config.demo_recording(), octopus.generate_reach())


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_a_saved_recording_is_rescaled_and_encoded(tmp_path, suffix):
    raw = _other_reach()
    path = octopus.save_recording(tmp_path / f"arm{suffix}", raw)
    config = ExperimentConfig(demo=str(path), **SHORT)
    assert config.demo == str(path.resolve()) and len(config.demo_sha256) == 64
    demo = task.demonstration(config)
    assert demo.arm_length == pytest.approx(config.robot_length, rel=1e-12)  # rescaled to 0.118 m
    expected = pipeline.scale_recording(raw, config.robot_length)
    np.testing.assert_allclose(demo.points, expected, atol=1e-12)
    builtin = task.demonstration(ExperimentConfig(**SHORT))
    assert np.max(np.abs(demo.goal - builtin.goal)) > 1e-3  # not the built-in reach's goal


def test_reproduce_runs_on_a_recording_and_config_json_records_it(tmp_path, saved):
    path = tmp_path / "arm.npz"
    path.write_bytes(saved)
    config = ExperimentConfig(demo=str(path), **SHORT)
    report = run(tmp_path / "out", config)
    stored = json.loads((tmp_path / "out" / "config.json").read_text())
    assert stored["demo"] == str(path.resolve())
    assert stored["demo_sha256"] == config.demo_sha256
    assert report["demonstration"]["demo"] == str(path.resolve())
    assert report["demonstration"]["goal_m"] == task.demonstration(config).goal.tolist()
    assert report["methods"]["rwr"]["runs"][0]["final"]["reward"] >= report["imitation"]["reward"]
    reach = report["demonstration"]["goal_workspace"]
    assert len(reach["distance_mm"]) == 3 and all(d >= 0 for d in reach["distance_mm"])


def test_resume_refuses_a_recording_that_has_changed(tmp_path, saved):
    path = tmp_path / "arm.npz"
    path.write_bytes(saved)
    config = ExperimentConfig(demo=str(path), **{**SHORT, "iterations": 0})
    run(tmp_path / "out", config)
    octopus.save_recording(path, _other_reach() * 1.01)  # same file name, other content
    with pytest.raises(UserInputError, match="resume: the recording .*arm.npz has changed"):
        run(tmp_path / "out", config.replace(demo=str(path)), resume=True)
    with pytest.raises(UserInputError, match="has changed since this config was made"):
        config.demo_recording()  # the config made before the change refuses it too


def _hairpin(n_frames: int = 20, n_points: int = 100) -> np.ndarray:
    """An arm that runs up 60 % of its length and straight back down beside itself."""
    s = np.linspace(0.0, 1.0, n_points)
    points = np.zeros((n_frames, n_points, 3))
    up = s <= 0.6
    for k in range(n_frames):
        points[k, up, 2] = 0.2 * s[up]
        points[k, ~up, 2] = 0.2 * (1.2 - s[~up])
        points[k, ~up, 1] = 0.004 * (1 + 0.1 * k / n_frames)
    return points


def _nan(points: np.ndarray) -> np.ndarray:
    points = points.copy()
    points[3, 5, 1] = np.nan
    return points


def _inf(points: np.ndarray) -> np.ndarray:
    points = points.copy()
    points[7, 2, 0] = np.inf
    return points


def _zero_length(points: np.ndarray) -> np.ndarray:
    points = points.copy()
    points[0] = points[0, :1]  # every point of the first frame at the base
    return points


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: octopus.generate_reach(n_frames=5), "5 frame\\(s\\); at least 8"),
        (lambda: octopus.generate_reach(n_points=6), "6 point\\(s\\) per frame; at least 8"),
        (lambda: _nan(octopus.generate_reach()), "not finite"),
        (lambda: _inf(octopus.generate_reach()), "not finite"),
        (_hairpin, "folds back on itself.*turns 1[0-9]{2} deg.*at most 90 deg"),
        (lambda: _zero_length(octopus.generate_reach()), "zero length in frame 0"),
        (lambda: np.zeros((20, 20, 3)), "zero length in frame 0"),
    ],
    ids=["few-frames", "few-points", "nan", "inf", "folds-back", "zero-length-frame", "all-zero"],
)
def test_a_bad_recording_is_one_line_before_anything_is_written(tmp_path, make, message):
    path = tmp_path / "bad.npz"
    np.savez(path, points=make())  # not save_recording: it refuses non-finite values itself
    out = tmp_path / "out"
    with pytest.raises(UserInputError, match=message) as refused:
        run(out, ExperimentConfig(demo=str(path), **SHORT))
    assert "\n" not in str(refused.value) and str(path) in str(refused.value)
    assert not out.exists()


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: octopus.generate_reach(n_frames=5), "at least 8"),
        (_hairpin, "folds back on itself"),
        (lambda: _nan(octopus.generate_reach()), "not finite"),
        (lambda: np.zeros((20, 20, 3)), "zero length"),
    ],
    ids=["few-frames", "folds-back", "nan", "zero-length"],
)
def test_the_command_line_refuses_a_bad_recording_with_exit_2(tmp_path, capsys, make, message):
    from stiffflop_sim import cli

    path = tmp_path / "bad.npz"
    np.savez(path, points=make())
    out = tmp_path / "out"
    code = cli.main(["reproduce", "--out", str(out), "--demo", str(path), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and re.search(message, err) and err.count("\n") == 1, err
    assert not out.exists()


def test_the_built_in_reach_and_a_noisy_one_pass_the_fold_check():
    """The fold check reads the smoothed backbone: 1 mm tracking noise turns raw 2 mm links by
    up to 178 deg, yet the noisy reach encodes."""
    noisy = octopus.generate_reach(noise_std=1e-3, seed=1)
    chords = np.diff(noisy, axis=1)
    unit = chords / np.linalg.norm(chords, axis=-1, keepdims=True)
    raw_turn = np.degrees(np.arccos(np.clip(np.sum(unit[:, 1:] * unit[:, :-1], -1), -1, 1)))
    assert raw_turn.max() > 90.0
    for raw in (octopus.generate_reach(), noisy):
        assert pipeline.scale_recording(raw, 0.118).shape == (pipeline.N_T, pipeline.N_S, 3)


@pytest.mark.parametrize(
    ("demo", "message"),
    [
        ("reach", "demo='reach'; allowed: a built-in motion \\(octopus\\) or a .npz/.csv"),
        ("missing.npz", "missing.npz"),
    ],
)
def test_an_unknown_motion_or_a_missing_file_is_refused(tmp_path, monkeypatch, demo, message):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(UserInputError, match=message):
        ExperimentConfig(demo=demo)


def test_a_malformed_csv_names_the_file(tmp_path):
    path = tmp_path / "arm.csv"
    path.write_text("frame,index,x,y\n0,0,1,2\n")
    with pytest.raises(UserInputError, match=f"{path}: the CSV header must be"):
        ExperimentConfig(demo=str(path))


def test_the_summary_warns_of_goals_outside_the_feasible_workspace():
    from stiffflop_learning.experiment.outputs.report import summary_text

    report = {
        "demonstration": {
            "goal_workspace": {"distance_mm": [0.0, 0.004, 7.2], "outside": [False, False, True]}
        },
        "imitation": {"reward": 0.5, "distances_mm": [5.0, 6.0, 9.0]},
        "config": {"runs": 1},
        "methods": {},
        "rollouts": 0,
        "wall_time_s": 0.0,
        "rollouts_per_second": None,
    }
    first = summary_text(report).splitlines()[0]
    assert first.startswith("warning: goals outside") and "t = 1: 7.2 mm" in first
    assert "t = 0.5" not in first
    report["demonstration"]["goal_workspace"]["outside"] = [False] * 3
    assert not summary_text(report).startswith("warning")

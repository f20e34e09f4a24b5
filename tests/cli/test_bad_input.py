"""What a new user gets wrong, refused in one line (exit 2) before any work, nothing written;
and the options that used to mislead.  The commands run in-process through ``cli.main``."""

from __future__ import annotations

import json
import os
import pathlib

import mujoco
import pytest

from stiffflop_sim import cli, output
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.model import resources
from stiffflop_sim.run.record import file_sha256
from stiffflop_sim.video import render

REPO = pathlib.Path(__file__).resolve().parents[2]


def one_line_refusal(capsys, argv) -> str:
    code = cli.main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("stiffflop: error: "), err
    return err


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    assert cli.main(["simulate", "--demo", "static", "--duration", "0.05", "--out", str(out)]) == 0
    return out


@pytest.fixture
def no_physics(monkeypatch):
    """Any physics step is a failure: the refusal must come before the work."""

    def stepped(*args, **kwargs):
        raise AssertionError("the command stepped the physics before refusing its --out")

    monkeypatch.setattr(mujoco, "mj_step", stepped)


def _commands(out: str, run_dir: pathlib.Path, tmp: pathlib.Path) -> dict:
    return {
        "simulate": ["simulate", "--demo", "static", "--out", out],
        "render": ["render", str(run_dir), "--out", out],
        "view": ["view", str(run_dir), "--out", out],
        "tip-errors": ["tip-errors", "--targets", "2", "--out", out],
        "bench": ["bench", "--seconds", "0.1", "--out", out],
        "primitives": ["primitives", "--out", out],
        "variability": ["variability", "--out", out],
        "variability-demos": ["variability-demos", "--out", out],
        "reproduce": ["reproduce", "--runs", "1", "--out", out],
        "new-goals": ["new-goals", "--from", str(tmp), "--write-goals", f"{out}/goals.npz"],
        "contextual-goals": ["contextual-goals", "--out", out],
    }


COMMANDS = (
    "simulate", "render", "view", "tip-errors", "bench", "primitives", "variability",
    "variability-demos", "reproduce", "new-goals", "contextual-goals",
)  # fmt: skip


@pytest.mark.parametrize("command", COMMANDS)
def test_an_out_below_a_file_is_refused_before_any_work(
    command, run_dir, tmp_path, capsys, no_physics
):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    out = str(blocker / "out")
    err = one_line_refusal(capsys, _commands(out, run_dir, tmp_path)[command])
    assert str(blocker) in err and "not a folder" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


@pytest.mark.parametrize("command", COMMANDS)
def test_an_unwritable_out_is_refused_before_any_work(
    command, run_dir, tmp_path, capsys, no_physics
):
    target = pathlib.Path("/sys/stiffflop-test/out")
    try:
        output.check_writable(target)
    except UserInputError:
        pass
    else:  # pragma: no cover - a machine whose /sys can be written
        pytest.skip("/sys is writable here")
    err = one_line_refusal(capsys, _commands(str(target), run_dir, tmp_path)[command])
    assert "is not writable" in err and str(target) in err
    assert not target.parent.exists()


def test_the_writability_check_leaves_nothing_behind(tmp_path):
    deep = tmp_path / "a" / "b" / "c"
    assert output.check_writable(deep) == deep
    assert list(tmp_path.iterdir()) == []  # the folders it made to probe are gone again
    with pytest.raises(UserInputError, match="--out .* is a file"):
        (tmp_path / "f").write_text("")
        output.out_folder(tmp_path / "f", ["x"])


def test_a_duration_beyond_the_memory_is_refused_before_allocating(tmp_path, capsys):
    out = tmp_path / "long"
    argv = ["simulate", "--demo", "static", "--duration", "1e9", "--out", str(out)]
    err = one_line_refusal(capsys, argv)
    assert "duration=1e+09 s" in err and "TiB" in err and "memory available" in err
    assert not out.exists()


def test_the_press_demo_runs_in_the_tissue_scene(tmp_path, capsys):
    out = tmp_path / "press"
    argv = ["simulate", "--demo", "press", "--duration", "0.05", "--out", str(out)]
    assert cli.main(argv) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scene"] == "tissue"
    assert summary["model_file"] == str(resources.model_dir() / "tissue.xml")
    err = one_line_refusal(capsys, [*argv[:-1], str(tmp_path / "x"), "--scene", "default"])
    assert "--scene default has none" in err and not (tmp_path / "x").exists()


def test_video_options_without_video_are_refused(tmp_path, capsys):
    out = tmp_path / "v"
    argv = ["simulate", "--demo", "static", "--out", str(out), "--fps", "10", "--camera", "front"]
    err = one_line_refusal(capsys, argv)
    assert "--fps, --camera" in err and "--video" in err and not out.exists()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["simulate", "--demo", "static", "--scene", "tissue", "--model", "m.xml"], "--model"),
        (["model", "--check", "--describe"], "--describe"),
    ],
)
def test_options_that_exclude_each_other_are_refused(argv, message, capsys):
    with pytest.raises(SystemExit) as exited:
        cli.main([*argv, *(["--out", "x"] if argv[0] == "simulate" else [])])
    assert exited.value.code == 2
    assert f"argument {message}: not allowed with" in capsys.readouterr().err


def test_new_goals_write_goals_takes_no_out(tmp_path, capsys):
    argv = ["new-goals", "--from", str(tmp_path), "--write-goals", str(tmp_path / "g.npz")]
    err = one_line_refusal(capsys, [*argv, "--out", str(tmp_path / "o")])
    assert "does not take --out" in err


def test_version(capsys):
    with pytest.raises(SystemExit) as exited:
        cli.main(["--version"])
    assert exited.value.code == 0
    from stiffflop_sim import __version__

    assert (
        capsys.readouterr().out.strip() == f"stiffflop {__version__}" and __version__[0].isdigit()
    )


@pytest.mark.parametrize("command", [None, *cli.COMMANDS])
def test_help_shows_each_default_once_and_no_flag_default(command, capsys):
    with pytest.raises(SystemExit):
        cli.main([command, "--help"] if command else ["--help"])
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps lines
    assert "(default: True)" not in text and "(default: False)" not in text
    for part in text.split(" --")[1:]:  # one option's help each
        assert part.count("(default:") <= 1, part


def test_modules_beyond_the_floor_name_the_allowed_range(tmp_path, capsys):
    err = one_line_refusal(capsys, ["reproduce", "--modules", "4", "--out", str(tmp_path / "r")])
    assert "allowed: --modules 1 to 3" in err and "generate it" not in err


# --- runs name their model in a way that works from any folder ---------------------------------
def test_a_relative_model_path_is_recorded_absolute(tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)
    out = tmp_path / "rel"
    argv = ["simulate", "--demo", "static", "--duration", "0.05", "--out", str(out)]
    assert cli.main([*argv, "--model", "models/stiffflop/scene.xml"]) == 0
    named = json.loads((out / "summary.json").read_text())["model_file"]
    assert named == str(REPO / "models" / "stiffflop" / "scene.xml")


def test_a_run_finds_a_shipped_model_by_its_bytes_wherever_it_was_made(run_dir, tmp_path):
    summary = json.loads((run_dir / "summary.json").read_text())
    moved = {**summary, "model_file": "/elsewhere/site-packages/stiffflop_sim/scene.xml"}
    assert render.run_model_path(tmp_path, moved, None) == resources.scene_xml()
    mine = tmp_path / "scene.xml"  # a model of the user's own, edited after the run
    mine.write_text(resources.scene_xml().read_text().replace("<mujoco", "<mujoco ", 1))
    theirs = {**summary, "model_file": str(mine), "model_sha256": file_sha256(mine)}
    theirs["robot_file_sha256"] = None  # no stiffflop.xml beside it
    assert render.run_model_path(tmp_path, theirs, None) == mine
    mine.write_text(mine.read_text().replace("<mujoco ", "<mujoco  ", 1))
    with pytest.raises(UserInputError, match="has changed since"):
        render.run_model_path(tmp_path, theirs, None)
    assert render.run_model_path(tmp_path, theirs, mine) == mine  # --model decides


def test_render_takes_a_model(run_dir, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # another folder than the one the run was made from
    scene = os.path.relpath(resources.scene_xml(), tmp_path)
    argv = ["render", str(run_dir), "--out", "video", "--model", scene]
    assert cli.main([*argv, "--width", "64", "--height", "48", "--fps", "10"]) == 0
    assert (tmp_path / "video" / "video.mp4").stat().st_size > 0


# --- reproduce --resume reads its settings from config.json ------------------------------------
def test_resume_takes_the_folders_settings_and_refuses_a_conflicting_one(tmp_path, capsys):
    out = str(tmp_path / "exp")
    first = ["reproduce", "--out", out, "--runs", "1", "--iterations", "1", "--seed", "3"]
    quiet = ["--evaluator", "kinematic", "--method", "rwr", "--no-video", "--quiet"]
    assert cli.main([*first, *quiet]) == 0
    capsys.readouterr()
    assert cli.main(["reproduce", "--out", out, "--resume", "--iterations", "2", "--quiet"]) == 0
    config = json.loads((tmp_path / "exp" / "config.json").read_text())
    assert config["seed"] == 3 and config["iterations"] == 2 and config["evaluator"] == "kinematic"
    capsys.readouterr()
    err = one_line_refusal(capsys, ["reproduce", "--out", out, "--resume", "--seed", "4"])
    assert "seed=4 differs" in err
    # on a folder with no experiment yet, --resume starts one with the options given
    fresh = ["reproduce", "--out", str(tmp_path / "new"), "--resume", *first[3:], *quiet]
    assert cli.main(fresh) == 0
    assert json.loads((tmp_path / "new" / "config.json").read_text())["seed"] == 3


def test_the_readmes_suite_calls_work():
    import re

    from stiffflop_sim.rl import suite

    calls = re.findall(r"`(suite\.load\([^`]*\))`", (REPO / "README.md").read_text())
    assert calls, "the README shows how to load a task"
    for call in calls:
        env = eval(call, {"suite": suite})  # the README's own words
        assert env.action_spec().shape[0] > 0


def test_messages_show_plain_numbers_and_the_unit_given(tmp_path, capsys):
    import numpy as np

    path = tmp_path / "jam.npz"
    cc = np.tile([0.06, 0.0, 0.3], (2, 2, 1))
    np.savez(path, t=np.array([0.0, 1.0]), cc=cc, stiffness=np.full((2, 2), -1.0))
    err = one_line_refusal(capsys, ["simulate", str(path), "--out", str(tmp_path / "o")])
    assert "stiffness[0, 0] = -1.0 is outside" in err and "np.float64" not in err
    argv = ["simulate", "--demo", "static", "--out", str(tmp_path / "o")]
    err = one_line_refusal(capsys, [*argv, "--max-tip-shift", "-1"])
    assert "--max-tip-shift -1.0 mm" in err  # not 'max_tip_shift=-0.001 m'


def test_a_three_module_policy_replays_from_any_folder_without_model(tmp_path, monkeypatch):
    out = tmp_path / "k3"
    argv = ["reproduce", "--out", str(out), "--modules", "3", "--runs", "1", "--iterations", "0"]
    assert cli.main([*argv, "--evaluator", "kinematic", "--no-video", "--quiet"]) == 0
    monkeypatch.chdir(tmp_path)
    assert cli.main(["simulate", str(out / "policy.npz"), "--out", "replay"]) == 0
    summary = json.loads((tmp_path / "replay" / "summary.json").read_text())
    assert summary["model_file"] == str(resources.scene_xml(3))  # the policy named its arm

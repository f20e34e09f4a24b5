"""The stiffflop command: good runs write their files, bad input is one line on stderr."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from stiffflop_sim.params import DEFAULT


def run_cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "stiffflop_sim.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def test_help_lists_subcommands():
    out = run_cli("--help")
    assert out.returncode == 0
    for name in ("simulate", "render", "bench", "tip-errors", "calibrate", "model"):
        assert name in out.stdout


def test_simulate_demo_writes_run_and_summary(tmp_path):
    out = run_cli("simulate", "--demo", "static", "--duration", "0.2", "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "run.npz").is_file()
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["n_steps"] == round(0.2 / DEFAULT.sim.timestep)  # one per physics step


def _bad_files(tmp_path):
    nan = tmp_path / "nan.npz"
    np.savez(nan, t=np.array([0.0, 1.0]), cc=np.full((2, 2, 3), np.nan))
    shape = tmp_path / "shape.npz"
    np.savez(shape, t=np.array([0.0, 1.0]), cc=np.zeros((2, 3)))
    key = tmp_path / "key.npz"
    np.savez(key, time=np.array([0.0, 1.0]))
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"garbage")
    return {
        "nan": nan,
        "shape": shape,
        "key": key,
        "corrupt": corrupt,
        "missing": tmp_path / "missing.npz",
    }


@pytest.mark.parametrize(
    "case,needle",
    [
        ("nan", "non-finite"),
        ("shape", "shape"),
        ("key", "lacks key"),
        ("corrupt", "not a readable"),
        ("missing", "does not exist"),
    ],
)
def test_bad_input_is_one_line_without_traceback(tmp_path, case, needle):
    path = _bad_files(tmp_path)[case]
    out = run_cli("simulate", str(path), "--out", str(tmp_path / "run"))
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("stiffflop: error:"), out.stderr
    assert needle in lines[0] and "Traceback" not in out.stderr


def test_negative_duration_is_a_clear_error(tmp_path):
    out = run_cli("simulate", "--demo", "static", "--duration", "-1", "--out", str(tmp_path))
    assert out.returncode == 2 and "duration" in out.stderr and "Traceback" not in out.stderr


def test_strict_rejects_an_infeasible_target(tmp_path):
    traj = tmp_path / "far.npz"
    np.savez(traj, t=np.array([0.0]), cc=np.array([[[0.052, 0.0, 0.8], [0.06, 0.0, 0.2]]]))
    out = run_cli(
        "simulate", str(traj), "--duration", "0.1", "--strict", "--out", str(tmp_path / "run")
    )
    assert out.returncode == 2 and "kPa" in out.stderr and "Traceback" not in out.stderr
    wide = ("--max-tip-shift", "20")  # mm: this target's projection moves the tip 7-15 mm
    loose = run_cli(
        "simulate", str(traj), "--duration", "0.1", *wide, "--out", str(tmp_path / "run")
    )
    assert loose.returncode == 0
    # the default projection moves both modules jointly to keep the tip; per module, only one
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["n_clipped_targets"] == 2
    per_module = run_cli(
        "simulate",
        str(traj),
        "--duration",
        "0.1",
        "--feasibility",
        "module",
        *wide,
        "--out",
        str(tmp_path / "run_module"),
    )
    assert per_module.returncode == 0
    summary = json.loads((tmp_path / "run_module" / "summary.json").read_text())
    assert summary["n_clipped_targets"] == 1
    # how far moving the target moved its tip: 7.2 mm jointly (a local optimum: an out-of-plane
    # shape reaches this tip), 15.4 mm per module
    by_tip = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert 0 < by_tip["projection_tip_shift_mm"] < 0.6 * summary["projection_tip_shift_mm"]


def test_model_files_are_current():
    out = run_cli("model", "--check")
    assert out.returncode == 0, out.stderr


def test_every_command_writes_into_a_folder_and_refuses_to_overwrite(tmp_path):
    args = ("simulate", "--demo", "static", "--duration", "0.05", "--out", str(tmp_path))
    assert run_cli(*args).returncode == 0
    again = run_cli(*args)
    assert again.returncode == 2 and "--force" in again.stderr
    assert again.stderr.count("\n") == 1
    assert run_cli(*args, "--force").returncode == 0
    a_file = tmp_path / "run.npz"
    refused = run_cli("simulate", "--demo", "static", "--duration", "0.05", "--out", str(a_file))
    assert refused.returncode == 2 and "is a file" in refused.stderr


def test_options_are_checked_before_the_simulation_runs(tmp_path):
    out = run_cli(
        "simulate", "--demo", "static", "--video", "--camera", "fornt", "--out", str(tmp_path)
    )
    assert out.returncode == 2 and "unknown camera 'fornt'" in out.stderr
    assert not (tmp_path / "run.npz").exists()  # nothing ran


def test_help_shows_every_default():
    out = run_cli("render", "--help")
    for option in ("--fps", "--width", "--height", "--camera"):
        assert option in out.stdout
    assert "(default: perspective)" in out.stdout and "(default: 30.0)" in out.stdout


def test_tip_errors_writes_its_report_and_figures(tmp_path):
    out = run_cli("tip-errors", "--targets", "2", "--hold", "0.5", "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    report = json.loads((tmp_path / "tip_errors.json").read_text())
    assert report["static"]["n_targets"] == 2
    for name in ("static_errors.png", "sweep_error.png", "sweep_paths.png"):
        assert (tmp_path / name).stat().st_size > 0, name


def test_a_reader_that_stops_early_gets_no_traceback():
    """``stiffflop model --check | head -0``: the closed pipe ends the command quietly.  The
    pipe's reading end is closed before the command writes, so every write meets it closed.
    (``--check`` prints one line in under a second; every command's output goes through the
    same handler, ``stiffflop_sim.cli.main``.)"""
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        result = subprocess.run(
            [sys.executable, "-m", "stiffflop_sim.cli", "model", "--check"],
            stdout=write_end,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
        )
    finally:
        os.close(write_end)
    assert result.returncode == 141, result.stderr
    assert result.stderr == ""

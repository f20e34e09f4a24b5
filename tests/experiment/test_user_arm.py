"""The experiment on a user's arm (``--model``): the config names the folder's scene, the limits
and the controller are the folder's, and a mismatch is one line."""

from __future__ import annotations

import json

import pytest

from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.rollouts.evaluators import experiment_arm
from stiffflop_sim import cli
from stiffflop_sim.model import resources
from stiffflop_sim.physics.layout import model_fingerprint

ARM = '[module]\nmax_beta = "80 deg"\n[material]\nyoungs_modulus = "100 kPa"\n'


@pytest.fixture(scope="module")
def folder(arm_folder):
    return arm_folder(ARM)


def test_model_settings_name_the_scene_and_count_its_modules(folder):
    settings = task.model_settings(folder)
    assert settings == {"model_path": str((folder / "scene.xml").resolve()), "n_modules": 2}
    assert task.model_settings(folder / "scene.xml") == settings
    shipped = task.model_settings(resources.scene_xml(3))
    assert shipped["n_modules"] == 3


def test_the_experiment_takes_the_folders_limits_and_map(folder):
    config = ExperimentConfig(**task.model_settings(folder))
    limits = task.robot_limits(task.arm_params(config))
    assert limits.max_beta == pytest.approx(80 * 3.141592653589793 / 180, rel=1e-15)
    model, controller, path = experiment_arm(config)
    assert controller.max_beta == limits.max_beta
    assert controller.map.fingerprint == model_fingerprint(model)
    assert str(path) == config.model_path
    # the shipped arm is unchanged by any of it
    assert task.arm_params(ExperimentConfig()).module.max_beta == 2 * 3.141592653589793 / 3


def test_reproduce_on_the_folder_records_it(folder, tmp_path):
    out = tmp_path / "exp"
    argv = ["reproduce", "--model", str(folder), "--evaluator", "kinematic", "--runs", "1"]
    argv += ["--iterations", "1", "--no-video", "--workers", "1", "--quiet", "--out", str(out)]
    assert cli.main(argv) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["model_path"] == str((folder / "scene.xml").resolve())
    # a rerun with --resume takes the arm from config.json
    assert cli.main(["reproduce", "--resume", "--out", str(out), "--quiet", "--no-video"]) == 0


def test_a_module_count_that_is_not_the_models_is_one_line(folder, tmp_path, capsys):
    argv = ["reproduce", "--model", str(folder), "--modules", "3", "--out", str(tmp_path)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--modules 3, but --model" in err and "has 2 modules" in err

"""The dm_env and Gymnasium environments on a user's arm (``model=`` a model folder)."""

from __future__ import annotations

import numpy as np
import pytest

from stiffflop_sim.errors import UserInputError
from stiffflop_sim.physics.layout import model_fingerprint
from stiffflop_sim.rl import suite

ARM = '[module]\nmax_beta = "70 deg"\n[material]\nyoungs_modulus = "110 kPa"\n'


@pytest.fixture(scope="module")
def folder(arm_folder):
    return arm_folder(ARM)


def test_reach_runs_on_the_folders_arm_with_its_controller(folder):
    env = suite.load("reach", {"model": str(folder), "random": 3, "time_limit": 0.05})
    step = env.reset()
    physics, task = env.physics, env.task
    assert task.model_file == (folder / "scene.xml").resolve()
    controller = task._controller(physics)
    assert controller.max_beta == pytest.approx(np.deg2rad(70), rel=1e-15)
    assert controller.map.fingerprint == model_fingerprint(physics.model.ptr)
    # the folder's arm: the chamber stiffness follows its modulus (110 / 90 kPa)
    packaged = suite.load("reach", {"random": 3, "time_limit": 0.05})
    packaged.reset()
    ratio = physics.model.jnt_stiffness[1] / packaged.physics.model.jnt_stiffness[1]
    # 1e-6: both stiffnesses went through MJCF text, which keeps them to 6 significant digits
    assert ratio == pytest.approx(110 / 90, rel=1e-6)
    while not step.last():
        step = env.step(np.zeros(env.action_spec().shape))
    assert np.isfinite(step.reward)


def test_gymnasium_takes_the_folder_too(folder):
    gymnasium = pytest.importorskip("gymnasium")
    import stiffflop_sim.rl.gym_envs  # noqa: F401  (registers the ids)

    env = gymnasium.make("StiffFlop/Reach-v0", model=str(folder), time_limit=0.05)
    obs, _ = env.reset(seed=1)
    assert np.all(np.isfinite(obs))
    assert env.unwrapped._env.task.model_file == (folder / "scene.xml").resolve()
    env.close()


def test_a_model_that_is_not_there_is_one_line(tmp_path):
    with pytest.raises(UserInputError, match="no such scene file or model folder"):
        suite.load("reach", {"model": str(tmp_path / "nothing")})

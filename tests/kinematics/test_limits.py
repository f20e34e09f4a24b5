"""The robot's workspace limits have one source, params.py; every place that states them agrees."""

from __future__ import annotations

import inspect
import math
import pathlib
import re

import numpy as np
import pytest

from stiffflop_learning.experiment import task
from stiffflop_sim.control.controller import CCController
from stiffflop_sim.kinematics import cc as kinematics
from stiffflop_sim.params import DEFAULT
from stiffflop_sim.rl import suite

ROOT = pathlib.Path(__file__).resolve().parents[2]
MODULE = DEFAULT.module


def test_the_source_states_the_papers_limits():
    # the paper: L0 <= L <= 1.8 L0 (80 % nominal elongation), beta <= 2 pi / 3
    assert MODULE.max_elongation == 0.8
    assert MODULE.max_beta == pytest.approx(2 * math.pi / 3, abs=1e-15)


def test_the_kinematics_defaults_are_the_params():
    assert kinematics.MAX_ELONGATION == MODULE.max_elongation
    assert kinematics.MAX_BETA == MODULE.max_beta


def test_the_controller_defaults_are_the_params():
    signature = inspect.signature(CCController)
    assert signature.parameters["max_elongation"].default == MODULE.max_elongation
    assert signature.parameters["max_beta"].default == MODULE.max_beta


def test_the_learning_core_gets_the_params():
    limits = task.robot_limits()
    assert limits.n_modules == DEFAULT.n_modules
    assert limits.rest_length == MODULE.rest_length
    assert limits.max_elongation == MODULE.max_elongation
    assert limits.max_beta == MODULE.max_beta
    assert task.demonstration().decoder.robot == limits


def test_the_reach_task_samples_inside_the_params():
    from stiffflop_sim.model import generator as model

    controller = CCController(model.load_model())
    random = np.random.RandomState(0)
    cc = np.array([suite.sample_target(controller, random)[0] for _ in range(20)])
    length, beta = cc[..., 0], cc[..., 2]
    rest = controller.map.rest_length
    assert np.all(length >= rest * (1 - 1e-6))
    assert np.all(length <= (1 + MODULE.max_elongation) * rest)
    assert np.all((beta >= 0) & (beta <= MODULE.max_beta))


@pytest.mark.parametrize("doc", ["README.md", "models/stiffflop/README.md"])
def test_the_documents_state_the_same_limits(doc):
    text = (ROOT / doc).read_text()
    elongation = 1 + MODULE.max_elongation
    assert re.search(rf"L0 <= L <= {elongation:g} L0", text), f"{doc}: L0 <= L <= 1.8 L0"
    assert re.search(r"beta <= 2 ?pi ?/ ?3", text), f"{doc}: beta <= 2 pi/3"
    assert MODULE.max_beta == pytest.approx(2 * math.pi / 3)

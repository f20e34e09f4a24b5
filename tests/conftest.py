"""Fixtures that many test modules share.

``scene``: the committed default scene (``models/stiffflop/scene.xml``) as loaded by the
project (``model.generator.load_model``); ``controller``: the default ``CCController`` on it.
Both are module-scoped, as each module's own copies were: a module that changes either (a
gain, ``opt.timestep``) changes only its own.  A module that needs another arm or controller
defines its own fixture of the same name, which takes precedence in that module.
"""

from __future__ import annotations

import pytest

from stiffflop_sim.control import CCController
from stiffflop_sim.model import load_model


@pytest.fixture(scope="module")
def scene():
    return load_model()


@pytest.fixture(scope="module")
def controller(scene):
    return CCController(scene)

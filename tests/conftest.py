"""Fixtures that many test modules share.

``scene``: the committed default scene (``models/stiffflop/scene.xml``) as loaded by the
project (``model.generator.load_model``); ``controller``: the default ``CCController`` on it.
Both are module-scoped, as each module's own copies were: a module that changes either (a
gain, ``opt.timestep``) changes only its own.  A module that needs another arm or controller
defines its own fixture of the same name, which takes precedence in that module.

``arm_folder(text)``: the model folder that ``stiffflop model --params F --out DIR`` writes for
the robot file ``text`` (one per text and session: writing one identifies its map).
``refused(argv)``: runs the command line and checks it ends in one line on stderr, exit 2;
returns that line.
``described_default``: what ``stiffflop model --describe`` prints for the shipped arm, parsed
(once per session: the description measures the arm's workspace and tip stiffness, ~14 s).
"""

from __future__ import annotations

import contextlib
import io
import json

import pytest

from stiffflop_sim import cli
from stiffflop_sim.control import CCController
from stiffflop_sim.model import load_model


@pytest.fixture(scope="module")
def scene():
    return load_model()


@pytest.fixture(scope="module")
def controller(scene):
    return CCController(scene)


@pytest.fixture(scope="session")
def arm_folder(tmp_path_factory):
    folders = {}

    def make(text: str):
        if text not in folders:
            root = tmp_path_factory.mktemp("arm")
            (root / "arm.toml").write_text(text)
            out = root / "arm"
            assert cli.main(["model", "--params", str(root / "arm.toml"), "--out", str(out)]) == 0
            folders[text] = out
        return folders[text]

    return make


@pytest.fixture
def refused(capsys):
    def run(argv) -> str:
        code = cli.main(argv)
        err = capsys.readouterr().err
        assert code == 2, err
        assert err.count("\n") == 1 and err.startswith("stiffflop: error: "), err
        return err

    return run


@pytest.fixture(scope="session")
def described_default() -> dict:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert cli.main(["model", "--describe"]) == 0
    return json.loads(out.getvalue())

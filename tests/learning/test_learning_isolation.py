"""The import graph: learning's numpy core loads no mujoco, and the simulator needs no learning.

Data flows one way (params -> model -> physics -> controller -> record -> learning and video):
``stiffflop_learning``'s core never loads mujoco; only ``stiffflop_learning.experiment`` runs the
simulator; no module of ``stiffflop_sim`` imports ``stiffflop_learning`` except the command line,
which dispatches to both.
"""

from __future__ import annotations

import ast
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CORE_MODULES = (
    "stiffflop_learning",
    "stiffflop_learning.contextual",
    "stiffflop_learning.dsgmr",
    "stiffflop_learning.gmm",
    "stiffflop_learning.gmr",
    "stiffflop_learning.octopus",
    "stiffflop_learning.pipeline",
    "stiffflop_learning.policy",
    "stiffflop_learning.primitives",
    "stiffflop_learning.realisations",
    "stiffflop_learning.recordings",
    "stiffflop_learning.retarget",
    "stiffflop_learning.rwr",
    "stiffflop_learning.rwr_regression",
    "stiffflop_learning.stiffness",
    "stiffflop_learning.surfaces",
)
COMMAND_LINE = ROOT / "stiffflop_sim" / "cli" / "__init__.py"  # the one that may name learning


def test_every_module_of_learning_is_core_or_experiment():
    found = {
        f"stiffflop_learning.{p.stem}"
        for p in (ROOT / "stiffflop_learning").glob("*.py")
        if p.stem != "__init__"
    }
    assert found == set(CORE_MODULES) - {"stiffflop_learning"}, (
        "name a new core module in CORE_MODULES"
    )
    assert (ROOT / "stiffflop_learning" / "experiment" / "__init__.py").is_file()


def test_learning_core_does_not_import_mujoco():
    code = (
        f"import sys, {', '.join(CORE_MODULES)}\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('mujoco', 'dm_control'))\n"
        "assert not bad, bad\n"
        "assert 'stiffflop_learning.experiment' not in sys.modules"
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr[-2000:]


def _imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_no_simulator_module_but_the_command_line_imports_learning():
    offenders = [
        path.name
        for path in sorted((ROOT / "stiffflop_sim").rglob("*.py"))
        if path != COMMAND_LINE and "stiffflop_learning" in _imported_packages(path)
    ]
    assert offenders == []
    # the command line imports each learning command's module when it is asked for
    from stiffflop_sim import cli

    modules = [module for module, _ in cli.COMMANDS.values() if module.startswith("stiffflop_l")]
    learning = {"reproduce", "primitives", "new-goals", "contextual-goals", "variability"}
    assert learning | {"variability-demos"} == {
        name for name, (module, _) in cli.COMMANDS.items() if module in modules
    }
    assert all(importlib.util.find_spec(module) is not None for module in modules)
    # and is the only simulator module that names a learning module to import at run time
    dynamic = [
        path.name
        for path in sorted((ROOT / "stiffflop_sim").rglob("*.py"))
        if path != COMMAND_LINE
        and "import_module(" in path.read_text()
        and '"stiffflop_learning' in path.read_text()
    ]
    assert dynamic == []


def test_the_check_sees_an_import_of_learning(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("def f():\n    from stiffflop_learning.experiment import reproduce\n")
    assert "stiffflop_learning" in _imported_packages(probe)

"""The simulator's stages import only downwards: params -> model -> physics -> controller ->
record -> video, probes and RL -> the command line (the README's data flow).

Read from the source (every ``import`` and ``from ... import``, also inside functions), not
from what happens to be loaded, so a lazy import that runs back up the flow fails here too.
"""

from __future__ import annotations

import ast
import os
import pathlib
import subprocess
import sys

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parent.parent / "stiffflop_sim"
# a stage imports only from stages of a lower rank; the base modules (errors, params, choices,
# atomic, output, interrupts) from each other alone; the command line (cli) from anything
RANK = {
    "base": 0,
    "kinematics": 1,
    "model": 1,
    "physics": 2,
    "control": 3,
    "run": 4,
    "video": 5,
    "probes": 5,
    "rl": 5,
    "sysid": 5,
    "cli": 6,
}


def stage_of(module: str) -> str | None:
    """The stage of the dotted module name (None: not the simulator's)."""
    parts = module.split(".")
    if parts[0] != "stiffflop_sim" or len(parts) == 1:
        return None
    return parts[1] if (PACKAGE / parts[1]).is_dir() and parts[1] in RANK else "base"


def imported_stages(path: pathlib.Path) -> set[tuple[str, int]]:
    """(stage, line) of every simulator module ``path`` imports."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
            if node.module == "stiffflop_sim":  # from stiffflop_sim import errors, params
                names = [f"stiffflop_sim.{alias.name}" for alias in node.names]
            found |= {(stage_of(name), node.lineno) for name in names}
        elif isinstance(node, ast.ImportFrom) and node.level > 0:
            found.add(("relative", node.lineno))
        elif isinstance(node, ast.Import):
            found |= {(stage_of(alias.name), node.lineno) for alias in node.names}
    return {(stage, line) for stage, line in found if stage is not None}


def violations(path: pathlib.Path) -> list[str]:
    module = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    mine = stage_of(module)
    if mine is None or module.endswith("__init__") and mine == "base":
        return []
    bad = []
    for stage, line in sorted(imported_stages(path)):
        if stage == "relative":
            bad.append(f"{path.name}:{line}: a relative import (the stages import by full name)")
        elif stage != mine and RANK[stage] >= RANK[mine]:
            bad.append(f"{module}:{line} ({mine}) imports from {stage}, which is not below it")
    return bad


def test_every_stage_imports_only_from_the_stages_below_it():
    modules = sorted(PACKAGE.rglob("*.py"))
    assert len(modules) > 40
    found = [line for path in modules for line in violations(path)]
    assert found == []


def test_every_subpackage_is_a_stage_of_the_flow():
    packages = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}
    assert packages - {"_models"} == set(RANK) - {"base"}


@pytest.mark.parametrize(
    "where, line",
    [
        ("model/probe.py", "from stiffflop_sim.control.controller import CCController"),
        ("physics/probe.py", "def f():\n    from stiffflop_sim.run import simulate\n"),
        ("video/probe.py", "from stiffflop_sim.probes import bench"),
        ("errors_probe.py", "import stiffflop_sim.model.generator"),
        ("probes/probe.py", "from stiffflop_sim.cli.options import load_scene"),
    ],
)
def test_the_check_sees_an_import_that_runs_back_up(where, line, tmp_path, monkeypatch):
    root = tmp_path / "stiffflop_sim"
    for stage in set(RANK) - {"base"}:
        (root / stage).mkdir(parents=True)
    path = root / where
    path.write_text(line + "\n")
    monkeypatch.setattr(f"{__name__}.PACKAGE", root)
    assert violations(path), line


CONTRACTS = ("kinematics", "model", "physics", "control", "run", "video", "probes", "rl", "sysid")


@pytest.mark.parametrize("stage", CONTRACTS)
def test_each_stage_imports_alone_and_exports_its_contract(stage):
    """``import stiffflop_sim.<stage>`` in a fresh interpreter (any of its modules imports the
    package first): no import cycle; every name of its ``__all__`` there, defined in the stage,
    and none hiding a module of the stage (``from stiffflop_sim.physics import identify`` must
    stay the module); and no stage at or above its rank loaded."""
    above = sorted(name for name, rank in RANK.items() if rank >= RANK[stage] and name != stage)
    code = (
        "import importlib, inspect, pkgutil, sys\n"
        f"c = importlib.import_module('stiffflop_sim.{stage}')\n"
        "assert c.__all__, 'no contract'\n"
        "missing = [n for n in c.__all__ if not hasattr(c, n)]\n"
        "assert not missing, missing\n"
        "defined = [n for n in c.__all__\n"
        "           if inspect.isclass(getattr(c, n)) or inspect.isfunction(getattr(c, n))]\n"
        "foreign = [n for n in defined\n"
        f"           if not getattr(c, n).__module__.startswith('stiffflop_sim.{stage}.')]\n"
        "assert not foreign, foreign\n"
        "modules = {info.name for info in pkgutil.iter_modules(c.__path__)}\n"
        "hidden = sorted(set(c.__all__) & modules)\n"
        "assert not hidden, hidden\n"
        f"above = {tuple(above)!r}\n"
        "print(sorted(m for m in sys.modules\n"
        "             if m.startswith('stiffflop_sim.') and m.split('.')[1] in above))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=PACKAGE.parent,
        env={**os.environ, "PYTHONPATH": str(PACKAGE.parent)},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.strip() == "[]"


EXPERIMENT = PACKAGE.parent / "stiffflop_learning" / "experiment"
# the experiment's roles, in the same one-way order: the task (config, task, goals) -> rollouts
# -> search and outputs -> the runner and the studies -> the reproduce command
EXPERIMENT_RANK = {
    "task": 0,
    "rollouts": 1,
    "search": 2,
    "outputs": 2,
    "runner": 3,
    "studies": 3,
    "cli": 4,
}


def experiment_role(module: str) -> str | None:
    """The role of a dotted module name inside ``stiffflop_learning.experiment`` (None: not)."""
    parts = module.split(".")
    if parts[:2] != ["stiffflop_learning", "experiment"] or len(parts) == 2:
        return None
    if parts[2] in EXPERIMENT_RANK:
        return parts[2]
    return "task" if parts[2] in ("config", "task", "goals") else None


def experiment_violations(path: pathlib.Path) -> list[str]:
    module = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    mine = experiment_role(module.removesuffix(".__init__"))
    bad = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
            if node.module == "stiffflop_learning.experiment":
                names = [f"{node.module}.{alias.name}" for alias in node.names]
        elif isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        else:
            continue
        for name in names:
            role = experiment_role(name)
            if role and role != mine and EXPERIMENT_RANK[role] >= EXPERIMENT_RANK[mine]:
                bad.append(f"{module}:{node.lineno} ({mine}) imports {name} ({role})")
    return bad


def test_the_experiments_roles_import_only_downwards():
    def top(path: pathlib.Path) -> str:  # the module or subpackage of experiment it is in
        return path.relative_to(EXPERIMENT).with_suffix("").parts[0]

    modules = [
        path
        for path in sorted(EXPERIMENT.rglob("*.py"))
        if experiment_role(f"stiffflop_learning.experiment.{top(path)}")
    ]
    assert len(modules) > 20
    assert [line for path in modules for line in experiment_violations(path)] == []


def test_the_experiment_check_sees_an_import_that_runs_back_up(tmp_path, monkeypatch):
    root = tmp_path / "stiffflop_learning" / "experiment" / "rollouts"
    root.mkdir(parents=True)
    probe = root / "probe.py"
    probe.write_text("def f():\n    from stiffflop_learning.experiment.search import history\n")
    monkeypatch.setattr(f"{__name__}.PACKAGE", tmp_path / "stiffflop_sim")
    assert experiment_violations(probe)

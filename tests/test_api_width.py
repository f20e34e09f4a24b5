"""Both packages' public functions stay narrow: at most ``MAX_PARAMETERS`` parameters each
(``__init__`` included, ``self``/``cls`` not); more configuration travels in frozen dataclasses
with keyword-only fields (``RunOptions``, ``ReferenceSettings``, ``RWRSettings``,
``ReproduceOptions``, ``NewGoalsSettings``, ``RunCost``), as ``ExperimentConfig`` does for the
experiment.

Read from the source, so a function that is never imported by a test is checked too.
"""

from __future__ import annotations

import ast
import dataclasses
import pathlib

import pytest

from stiffflop_learning.experiment.outputs.report import RunCost
from stiffflop_learning.experiment.runner import ReproduceOptions
from stiffflop_learning.experiment.studies.new_goals import NewGoalsSettings
from stiffflop_learning.rwr import RWRSettings
from stiffflop_sim.control import ReferenceSettings
from stiffflop_sim.run import RunOptions

ROOT = pathlib.Path(__file__).resolve().parent.parent
MAX_PARAMETERS = 8


def _public(name: str) -> bool:
    return not name.startswith("_") or name == "__init__"


def _count(function: ast.FunctionDef | ast.AsyncFunctionDef, method: bool) -> int:
    args = function.args
    names = [a.arg for a in (*args.posonlyargs, *args.args, *args.kwonlyargs)]
    names += [a.arg for a in (args.vararg, args.kwarg) if a is not None]
    return len(names) - (1 if method and names and names[0] in ("self", "cls") else 0)


def wide_functions(path: pathlib.Path) -> list[str]:
    """'module:line name (n parameters)' of every public function or method that is too wide."""
    found = []

    def check(function, method: bool, owner: str = "") -> None:
        n = _count(function, method)
        if _public(function.name) and n > MAX_PARAMETERS:
            where = f"{path.relative_to(ROOT)}:{function.lineno}"
            found.append(f"{where} {owner}{function.name} ({n} parameters)")

    functions = (ast.FunctionDef, ast.AsyncFunctionDef)
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, functions):
            check(node, method=False)
        elif isinstance(node, ast.ClassDef) and _public(node.name):
            for item in node.body:
                if isinstance(item, functions):
                    check(item, method=True, owner=f"{node.name}.")
    return found


@pytest.mark.parametrize("package", ["stiffflop_sim", "stiffflop_learning"])
def test_no_public_function_takes_more_than_eight_parameters(package):
    modules = sorted((ROOT / package).rglob("*.py"))
    assert len(modules) > 30
    assert [line for path in modules for line in wide_functions(path)] == []


def test_the_configuration_dataclasses_are_frozen_and_keyword_only():
    for cls in (
        RunOptions,
        ReferenceSettings,
        RWRSettings,
        ReproduceOptions,
        NewGoalsSettings,
        RunCost,
    ):
        assert cls.__dataclass_params__.frozen, cls.__name__
        assert all(field.kw_only for field in dataclasses.fields(cls)), cls.__name__

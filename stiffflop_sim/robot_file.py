"""The robot description file: a TOML file of ``RobotParams``, keyed as ``model --describe``.

A file names only what differs from the default arm; every other value is the default::

    n_modules = 2

    [material]
    youngs_modulus = 150000.0   # Pa
    damping_time = "12 ms"      # a number in the key's unit, or a string with a unit

    [pneumatic]
    tau = 0.057                 # s

The tables and keys are the ``group.field`` keys of ``params.describe`` (``material``,
``module``, ``jamming``, ``pneumatic``, ``tissue``, ``sim``), and ``n_modules`` at the top.
Each value is checked against its field: a number in the unit ``describe`` gives (SI), or a
string ``"<number> <unit>"`` in that unit or one of its listed multiples (``UNITS``: ``"150
kPa"``, ``"57 ms"``, ``"120 deg"``); an integer field takes an integer, a text field one of its
allowed words.  An unknown table or key, a wrong type, a unit that is not the key's, or a value
``RobotParams.validate`` refuses is one ``UserInputError`` naming the file, the key, the value
and what is allowed.

``write_robot_file`` writes every value of a ``RobotParams`` (the resolved file of a model
folder), each with its unit and whether it differs from the default; reading it back gives the
same ``RobotParams``.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import re
import sys

from stiffflop_sim.atomic import atomic_write_text
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.params import DEFAULT, RobotParams, describe

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10: the same parser, from PyPI (pyproject.toml)
    import tomli as tomllib

__all__ = [
    "GROUPS",
    "UNITS",
    "differences",
    "read_robot_file",
    "robot_params",
    "write_robot_file",
]

# the tables of the file: RobotParams' groups, in describe's order
GROUPS = ("module", "material", "sim", "jamming", "pneumatic", "tissue")
# the multiples a value given as text may use, per unit of ``describe``: factor to that unit
UNITS = {
    "Pa": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "bar": 1e5},
    "m": {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    "s": {"s": 1.0, "ms": 1e-3},
    "rad": {"rad": 1.0, "deg": math.pi / 180.0},
    "kg": {"kg": 1.0, "g": 1e-3},
    "kg/m^3": {"kg/m^3": 1.0, "g/cm^3": 1e3},
    "m/s^2": {"m/s^2": 1.0},
}
_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S+)\s*$")


def _fields(params: RobotParams) -> dict:
    """{"group.field": (dataclasses.Field, unit)} of every settable parameter."""
    described = describe(params)
    out = {}
    for group in GROUPS:
        for field in dataclasses.fields(getattr(params, group)):
            out[f"{group}.{field.name}"] = (field, described[f"{group}.{field.name}"]["unit"])
    return out


def differences(params: RobotParams) -> dict:
    """{describe key: (this arm's value, the default arm's entry)} of every settable parameter
    in which ``params`` differs from the default arm (``DEFAULT``), in describe's order."""
    mine, default = describe(params), describe(DEFAULT)
    return {
        key: (entry["value"], default[key])
        for key, entry in mine.items()
        if key != "derived" and entry["value"] != default[key]["value"]
    }


def _value(where: str, key: str, raw, unit: str, default):
    """``raw`` as the field's value, or a one-line refusal naming ``where`` and ``key``."""
    shown = f"{where}: {key} = {raw!r}"
    if isinstance(default, str):
        if not isinstance(raw, str):
            raise UserInputError(f"{shown}; must be text, e.g. {default!r}")
        return raw
    if isinstance(default, bool) or isinstance(raw, bool):
        raise UserInputError(f"{shown}; must be a number, not true/false")
    if isinstance(default, int):
        if not isinstance(raw, int):
            raise UserInputError(f"{shown}; must be an integer, e.g. {default}")
        return raw
    if isinstance(raw, str):
        match = _QUANTITY.match(raw)
        allowed = UNITS.get(unit, {unit: 1.0} if unit else {})
        if not match or match.group(2) not in allowed:
            units = ", ".join(allowed) or "none: a plain number"
            raise UserInputError(
                f"{shown}; give a number in {unit or 'no unit'}, or text with a unit ({units})"
            )
        value = float(match.group(1)) * allowed[match.group(2)]
    elif isinstance(raw, (int, float)):
        value = float(raw)
    else:
        raise UserInputError(f"{shown}; must be a number in {unit or 'no unit'}")
    if not math.isfinite(value):
        raise UserInputError(f"{shown}; must be finite")
    return value


def robot_params(table: dict, where: str = "robot file") -> RobotParams:
    """The ``RobotParams`` a parsed robot file (``table``, as ``tomllib`` returns it) names:
    the default arm with the file's values, checked (``RobotParams.validate``).  With
    ``n_modules``, the defaults that depend on the arm's length follow the count
    (``RobotParams.with_modules``) unless the file gives them."""
    fields = _fields(DEFAULT)
    changes = {}
    for name, entry in table.items():
        if name == "n_modules":
            if isinstance(entry, bool) or not isinstance(entry, int) or entry < 1:
                raise UserInputError(f"{where}: n_modules = {entry!r}; must be an integer >= 1")
            changes["n_modules"] = entry
            continue
        if name not in GROUPS:
            raise UserInputError(
                f"{where}: unknown key {name!r}; allowed: n_modules and the tables "
                f"{', '.join(f'[{g}]' for g in GROUPS)}"
            )
        if not isinstance(entry, dict):
            raise UserInputError(f"{where}: {name} = {entry!r}; must be a table [{name}]")
        for key, raw in entry.items():
            full = f"{name}.{key}"
            if full not in fields:
                known = ", ".join(k.split(".", 1)[1] for k in fields if k.startswith(name + "."))
                raise UserInputError(f"{where}: unknown key {full!r}; [{name}] has: {known}")
            default = getattr(getattr(DEFAULT, name), key)
            changes[f"{name}__{key}"] = _value(where, full, raw, fields[full][1], default)
    params = DEFAULT
    if "n_modules" in changes:  # the length-dependent defaults follow the count
        params = params.with_modules(changes.pop("n_modules"))
    params = params.replace(**changes)
    try:
        params.validate()
    except UserInputError as exc:
        raise UserInputError(f"{where}: {exc}") from None
    return params


def read_robot_file(path: str | pathlib.Path) -> RobotParams:
    """The ``RobotParams`` of the robot file ``path`` (module docstring)."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise UserInputError(f"robot file {path} does not exist")
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise UserInputError(f"robot file {path} is not UTF-8 text: {exc.reason}") from None
    except tomllib.TOMLDecodeError as exc:
        raise UserInputError(f"robot file {path} is not valid TOML: {exc}") from None
    return robot_params(table, str(path))


def _toml(value) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, float):
        return repr(value)  # shortest round-trip form: reads back to the same float
    return str(value)


def write_robot_file(params: RobotParams, path: str | pathlib.Path, *, header: str = "") -> None:
    """Write every parameter of ``params`` as a robot file (atomically): each value with its
    unit, marked where it differs from the default arm; ``header`` lines open it as comments."""
    params.validate()
    fields = _fields(params)
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    lines += [
        "# Every value in the unit its comment gives (SI); '(default)' where it is the default",
        "# arm's. Keys: stiffflop model --describe.",
        "",
        f"n_modules = {params.n_modules}",
    ]
    for group in GROUPS:
        lines += ["", f"[{group}]"]
        for full, (field, unit) in fields.items():
            if not full.startswith(group + "."):
                continue
            value = getattr(getattr(params, group), field.name)
            same = value == getattr(getattr(DEFAULT, group), field.name)
            note = " ".join(part for part in (unit, "(default)" if same else "") if part)
            lines.append(f"{field.name} = {_toml(value)}" + (f"  # {note}" if note else ""))
    atomic_write_text(path, "\n".join(lines) + "\n")

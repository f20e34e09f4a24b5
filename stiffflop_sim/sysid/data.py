"""A user's measurements: a folder of CSV files, one experiment each, checked as they are read.

Header row, then one row per sample (``t`` strictly increasing)::

    t                  s, strictly increasing
    p_{i}_{k}          commanded pressure of module i's chamber k, Pa in [0, p_max]
                       (modules from 1, chambers 0..2; all 3K columns)
    v_{i}              optional: module i's stiffening (jamming) input in [0, 1]
    f_x, f_y, f_z      optional (all three): tip load, N, in the robot base frame
    pm_{i}_{k}         optional: measured chamber pressure, Pa (checked and kept; the fit
                       uses the tip alone)
    tip_x, tip_y, tip_z  measured tip position, m, in the frame of site ``m1_base``

Any fault (a missing or unknown column, a module the arm does not have, a value that is not a
finite number, ``t`` not increasing, a pressure outside [0, p_max], v outside [0, 1]) is one
``UserInputError`` naming the file, the column or row, and what is allowed.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import pathlib
import re

import numpy as np

from stiffflop_sim.atomic import atomic_write_text
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.params import RobotParams

__all__ = ["Experiment", "read_experiment", "read_experiments", "write_experiment"]

TIP = ("tip_x", "tip_y", "tip_z")
FORCE = ("f_x", "f_y", "f_z")
_INDEXED = re.compile(r"^(p|pm|v)_(\d+)(?:_(\d+))?$")


@dataclasses.dataclass(frozen=True)
class Experiment:
    """One measured run: inputs and the measured tip, per sample."""

    name: str
    t: np.ndarray  # (T,) s
    pressure: np.ndarray  # (T, K, 3) Pa, commanded
    tip: np.ndarray  # (T, 3) m, in the m1_base frame
    stiffening: np.ndarray | None = None  # (T, K) in [0, 1]
    tip_force: np.ndarray | None = None  # (T, 3) N, base frame
    measured_pressure: dict | None = None  # {(module, chamber): (T,) Pa}

    @property
    def jammed(self) -> bool:
        return self.stiffening is not None and bool((self.stiffening > 0).any())


def _allowed(n_modules: int) -> str:
    return (
        f"t, p_i_k and optional pm_i_k (module i in 1..{n_modules}, chamber k in 0..2), "
        f"optional v_i, optional f_x f_y f_z, and tip_x tip_y tip_z"
    )


def _columns(path: pathlib.Path, header: list[str], n_modules: int) -> None:
    """Refuse an unknown, duplicated or missing column of ``header``."""
    where = f"{path}: column"
    seen = set()
    for name in header:
        if name in seen:
            raise UserInputError(f"{where} {name!r} appears twice")
        seen.add(name)
        match = _INDEXED.match(name)
        if name in ("t", *TIP, *FORCE):
            continue
        if not match or (match.group(1) == "v") != (match.group(3) is None):
            raise UserInputError(f"{where} {name!r} is unknown; allowed: {_allowed(n_modules)}")
        module = int(match.group(2))
        if not 1 <= module <= n_modules:
            raise UserInputError(
                f"{where} {name!r} names module {module}; this arm has modules 1..{n_modules}"
            )
        if match.group(3) is not None and int(match.group(3)) > 2:
            raise UserInputError(f"{where} {name!r} names chamber {match.group(3)}; allowed 0..2")
    required = ["t", *TIP] + [f"p_{i}_{k}" for i in range(1, n_modules + 1) for k in range(3)]
    missing = [name for name in required if name not in seen]
    if missing:
        raise UserInputError(
            f"{path}: missing column(s) {', '.join(missing)}; required: "
            f"t, tip_x, tip_y, tip_z and p_i_k for i in 1..{n_modules}, k 0..2"
        )
    given = [name for name in FORCE if name in seen]
    if given and len(given) != 3:
        raise UserInputError(
            f"{path}: columns {', '.join(given)} without the rest of f_x, f_y, f_z"
        )


def _numbers(path: pathlib.Path, header: list[str], rows: list[list[str]]) -> np.ndarray:
    """(T, C) floats of ``rows``, every cell a finite number."""
    values = np.empty((len(rows), len(header)))
    for r, row in enumerate(rows):
        line = r + 2  # the file's line: the header is line 1
        if len(row) != len(header):
            raise UserInputError(
                f"{path}: row {line} has {len(row)} values; the header has {len(header)} columns"
            )
        for c, cell in enumerate(row):
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise UserInputError(
                    f"{path}: row {line}, column {header[c]!r}: {cell.strip()!r}; must be a "
                    "finite number"
                )
            values[r, c] = value
    return values


def _check_range(path, name, column: np.ndarray, low: float, high: float, unit: str) -> None:
    bad = np.flatnonzero((column < low) | (column > high))
    if bad.size:
        unit = f" {unit}" if unit else ""
        raise UserInputError(
            f"{path}: row {bad[0] + 2}, column {name!r}: {column[bad[0]]:g}{unit}; allowed "
            f"[{low:g}, {high:g}]{unit}"
        )


def read_experiment(path: str | pathlib.Path, params: RobotParams) -> Experiment:
    """One CSV file of measurements (module docstring) for the arm ``params``."""
    path = pathlib.Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise UserInputError(f"{path} is not UTF-8 text: {exc.reason}") from None
    except OSError as exc:
        raise UserInputError(f"{path} cannot be read ({exc.strerror})") from None
    lines = [row for row in csv.reader(text.splitlines()) if any(c.strip() for c in row)]
    if len(lines) < 3:
        raise UserInputError(f"{path}: needs a header row and at least 2 samples")
    header = [name.strip() for name in lines[0]]
    k = params.n_modules
    _columns(path, header, k)
    values = _numbers(path, header, lines[1:])
    col = {name: values[:, c] for c, name in enumerate(header)}
    t = col["t"]
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        raise UserInputError(
            f"{path}: row {back[0] + 3}, column 't': {t[back[0] + 1]:g} s after {t[back[0]]:g} "
            "s; t must be strictly increasing"
        )
    p_max = params.module.max_pressure
    pressure = np.empty((t.size, k, 3))
    for i in range(k):
        for c in range(3):
            name = f"p_{i + 1}_{c}"
            _check_range(path, name, col[name], 0.0, p_max, "Pa")
            pressure[:, i, c] = col[name]
    stiffening = None
    if any(f"v_{i}" in col for i in range(1, k + 1)):
        stiffening = np.zeros((t.size, k))
        for i in range(k):
            if f"v_{i + 1}" in col:
                _check_range(path, f"v_{i + 1}", col[f"v_{i + 1}"], 0.0, 1.0, "")
                stiffening[:, i] = col[f"v_{i + 1}"]
    force = np.stack([col[n] for n in FORCE], axis=1) if "f_x" in col else None
    measured = {
        (int(m.group(2)), int(m.group(3))): col[name]
        for name in header
        if (m := _INDEXED.match(name)) and m.group(1) == "pm"
    }
    return Experiment(
        name=path.stem,
        t=t,
        pressure=pressure,
        tip=np.stack([col[n] for n in TIP], axis=1),
        stiffening=stiffening,
        tip_force=force,
        measured_pressure=measured or None,
    )


def read_experiments(folder: str | pathlib.Path, params: RobotParams) -> list[Experiment]:
    """Every ``*.csv`` of ``folder``, in name order (other files are left alone)."""
    folder = pathlib.Path(folder)
    if not folder.is_dir():
        raise UserInputError(f"--data {folder} is not a folder of CSV files")
    files = sorted(folder.glob("*.csv"))
    if not files:
        raise UserInputError(f"--data {folder} holds no *.csv file")
    return [read_experiment(path, params) for path in files]


def write_experiment(path: str | pathlib.Path, exp: Experiment) -> None:
    """``exp`` as a CSV file that ``read_experiment`` reads back (atomically)."""
    n_modules = exp.pressure.shape[1]
    header, columns = ["t"], [exp.t]
    for i in range(n_modules):
        for c in range(3):
            header.append(f"p_{i + 1}_{c}")
            columns.append(exp.pressure[:, i, c])
    if exp.stiffening is not None:
        for i in range(n_modules):
            header.append(f"v_{i + 1}")
            columns.append(exp.stiffening[:, i])
    if exp.tip_force is not None:
        header += list(FORCE)
        columns += list(exp.tip_force.T)
    for (i, c), values in sorted((exp.measured_pressure or {}).items()):
        header.append(f"pm_{i}_{c}")
        columns.append(values)
    header += list(TIP)
    columns += list(exp.tip.T)
    table = np.stack(columns, axis=1)
    lines = [",".join(header)] + [",".join(repr(float(v)) for v in row) for row in table]
    atomic_write_text(path, "\n".join(lines) + "\n")

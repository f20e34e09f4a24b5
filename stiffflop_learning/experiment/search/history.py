"""``History``: every rollout of one run, in order, and its checkpoint file.

A checkpoint is data, never code: JSON with a format name and version that are checked, so
that resuming from a folder someone sent you cannot run anything.  Arrays are written as
nested lists (NaN as null); floats round-trip exactly (JSON keeps ``repr`` precision).

Reading one checks everything before it is used: the record (``History.load_json``: every
key, JSON type, shape and range, and that the failures are the rollouts not ok) and the
search's state (the keys and JSON types of the state a fresh search of the same settings
has, ``_check_like``; the search itself then checks that its samples are the record's).  A
file that fails is one ``UserInputError`` line naming it.  A damaged checkpoint is refused,
not recovered: the writer is atomic (``stiffflop_sim.atomic``), so a truncated or garbled
file was not written by it (an older writer, a copy cut short, a failing disk: worth
knowing); deleting it makes ``--resume`` run that run again from its seed, which gives the
same numbers (runs are independent and seeded), the other runs' checkpoints kept.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np

from stiffflop_learning.experiment.config import check_format, read_json
from stiffflop_learning.experiment.rollouts.evaluators import Rollout
from stiffflop_learning.rwr import STATE_ADDED
from stiffflop_sim.atomic import atomic_write_text
from stiffflop_sim.errors import UserInputError

__all__ = ["CHECKPOINT_DIR", "History", "load_checkpoint", "load_rwr_search", "save_checkpoint"]

CHECKPOINT_DIR = "checkpoints"
CHECKPOINT_FORMAT = "stiffflop-experiment-checkpoint"
CHECKPOINT_VERSION = 1


class History:
    """Every rollout of a run, in order: policies (n, P), goals (n, 9), rewards (n,),
    distances (n, 3) m (NaN for failed rollouts), ok (n,), failures [(index, message)], and
    the best rollout so far with its physics record (``best``: not saved, so None after a
    resume until a new rollout beats the record)."""

    def __init__(self, policy_dim: int):
        self.policies = np.empty((0, policy_dim))
        self.goals = np.empty((0, 9))
        self.rewards = np.empty(0)
        self.distances = np.empty((0, 3))
        self.ok = np.empty(0, dtype=bool)
        self.failures: list[tuple[int, str]] = []
        self.best: Rollout | None = None

    @property
    def n(self) -> int:
        return self.rewards.size

    def add(self, policy, rollout: Rollout) -> None:
        if not rollout.ok:
            self.failures.append((self.n, rollout.message))
        # earliest on ties, and after a resume only a rollout that beats every one on record
        # (their records are not saved): ``best`` is then the rollout at ``best_index``
        record_best = self.best.reward if self.best is not None else self.rewards.max(initial=-1.0)
        if rollout.reward > record_best:
            self.best = rollout
        self.policies = np.vstack([self.policies, policy])
        self.goals = np.vstack([self.goals, rollout.goal])
        self.rewards = np.append(self.rewards, rollout.reward)
        self.distances = np.vstack([self.distances, rollout.distances])
        self.ok = np.append(self.ok, rollout.ok)

    @property
    def best_index(self) -> int:
        return int(np.argmax(self.rewards))

    def to_json(self) -> dict:
        return {
            "policies": _encode(self.policies),
            "goals": _encode(self.goals),
            "rewards": _encode(self.rewards),
            "distances": _encode(self.distances),
            "ok": self.ok.tolist(),
            "failures": [[int(i), str(m)] for i, m in self.failures],
        }

    def load_json(self, blob: dict) -> None:
        """Restore ``to_json()``'s output; ValueError (naming the key) if it is not such a
        record: other keys, other JSON types, rows of other lengths, non-finite policies or
        rewards, rewards outside [0, 1], or failures that are not the rollouts not ok."""
        if not isinstance(blob, dict) or set(blob) != set(RECORD_KEYS):
            keys = sorted(blob) if isinstance(blob, dict) else type(blob).__name__
            raise ValueError(f"its record has keys {keys}; expected {list(RECORD_KEYS)}")
        policies = _numbers(blob["policies"], "policies", self.policies.shape[1])
        n = policies.shape[0]
        goals = _numbers(blob["goals"], "goals", 9, n, missing=True)
        rewards = _numbers(blob["rewards"], "rewards", None, n)
        distances = _numbers(blob["distances"], "distances", 3, n, missing=True)
        if np.any((rewards < 0) | (rewards > 1)):
            raise ValueError(
                f"rewards[{int(np.argmax((rewards < 0) | (rewards > 1)))}] is outside [0, 1]"
            )
        ok = blob["ok"]
        if not (isinstance(ok, list) and len(ok) == n and all(isinstance(v, bool) for v in ok)):
            raise ValueError(f"'ok' must be a list of {n} true/false")
        failures = blob["failures"]
        if not (
            isinstance(failures, list)
            and all(
                isinstance(f, list) and len(f) == 2 and _is_int(f[0]) and isinstance(f[1], str)
                for f in failures
            )
        ):
            raise ValueError("'failures' must be a list of [rollout, message] pairs")
        if [f[0] for f in failures] != [i for i, good in enumerate(ok) if not good]:
            raise ValueError("'failures' are not the rollouts whose 'ok' is false")
        self.policies, self.goals = policies, goals
        self.rewards, self.distances = rewards, distances
        self.ok = np.array(ok, dtype=bool).reshape(-1)
        self.failures = [(int(i), str(m)) for i, m in failures]
        self.best = None  # its record is not saved: the caller re-evaluates if it needs one


RECORD_KEYS = ("policies", "goals", "rewards", "distances", "ok", "failures")


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value) -> bool:
    """A JSON number a float holds (not a bool, not an integer beyond any float)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        float(value)
    except OverflowError:
        return False
    return True


def _numbers(value, name: str, width: int | None, rows: int | None = None, *, missing=False):
    """A JSON list of numbers (``width`` None) or of rows of ``width`` numbers, as floats;
    ``rows`` of them if given.  ``missing``: null (a NaN: a failed rollout's) allowed, else
    every value must be finite.  ValueError naming ``name`` otherwise."""
    shape = "a list of numbers" if width is None else f"a list of rows of {width} numbers"
    if not isinstance(value, list):
        raise ValueError(f"{name!r} must be {shape}, got {type(value).__name__}")
    flat = value
    if width is not None:
        if not all(isinstance(row, list) and len(row) == width for row in value):
            raise ValueError(f"{name!r} must be {shape}")
        flat = [v for row in value for v in row]
    if not all(_is_number(v) or (missing and v is None) for v in flat):
        raise ValueError(f"{name!r} must be {shape}{' or null' if missing else ''}")
    if rows is not None and len(value) != rows:
        raise ValueError(f"{name!r} has {len(value)} rows; the record has {rows} rollouts")
    out = np.array(value, dtype=float).reshape(-1 if width is None else (-1, width))
    if not missing and not np.all(np.isfinite(out)):
        raise ValueError(f"{name!r} holds a value that is not finite")
    return out


def _with_added(template, value):
    """``value`` with each key that ``template`` has, ``value`` lacks and ``rwr.STATE_ADDED``
    names, at any depth, set to its value there (a checkpoint written before that key)."""
    if not (isinstance(template, dict) and isinstance(value, dict)):
        return value
    out = {key: _with_added(template.get(key), item) for key, item in value.items()}
    for key in template.keys() - value.keys():
        if key in STATE_ADDED:
            out[key] = STATE_ADDED[key]
    return out


def _check_like(template, value, where: str = "search") -> None:
    """ValueError unless the JSON ``value`` has the structure of ``template`` (a fresh
    search's encoded ``state_dict()``): the same keys, and at each leaf the same JSON type
    (a number, finite, for a number; a number or null for a null; a list of numbers, or of
    rows of numbers, for a list, of the template's shape where the template's list is not
    empty: arrays that grow with the run are empty in a fresh search)."""
    if isinstance(template, dict):
        if not isinstance(value, dict) or set(value) != set(template):
            keys = sorted(value) if isinstance(value, dict) else type(value).__name__
            raise ValueError(f"{where} has keys {keys}; expected {sorted(template)}")
        for key in template:
            _check_like(template[key], value[key], f"{where}.{key}")
    elif isinstance(template, list):
        array = _nested_numbers(value, where)
        expected = np.shape(np.array(template, dtype=float))
        if template and array.shape != expected:
            raise ValueError(f"{where} has shape {array.shape}; expected {expected}")
    elif isinstance(template, bool) or isinstance(template, str):
        if type(value) is not type(template):
            raise ValueError(f"{where} is {_short(value)}; expected a {type(template).__name__}")
    elif _is_int(template):
        if not _is_int(value):
            raise ValueError(f"{where} is {_short(value)}; expected an integer")
    elif isinstance(template, float):
        if not (_is_number(value) and np.isfinite(value)):
            raise ValueError(f"{where} is {_short(value)}; expected a finite number")
    elif template is None:
        if value is not None and not (_is_number(value) and np.isfinite(value)):
            raise ValueError(f"{where} is {_short(value)}; expected null or a number")
    else:  # pragma: no cover - a state_dict holds only JSON types once encoded
        raise TypeError(f"{where}: no check for {type(template).__name__}")


def _nested_numbers(value, where: str) -> np.ndarray:
    """A rectangular JSON list of lists ... of finite numbers, as a float array."""
    if not isinstance(value, list):
        raise ValueError(f"{where} is {_short(value)}; expected a list of numbers")
    stack = list(value)
    while stack:
        item = stack.pop()
        if isinstance(item, list):
            stack.extend(item)
        elif not (_is_number(item) and np.isfinite(item)):
            raise ValueError(f"{where} holds {_short(item)}; expected finite numbers")
    try:
        return np.array(value, dtype=float)
    except ValueError:  # ragged: rows of different lengths or depths
        raise ValueError(f"{where} is not a rectangular list of numbers") from None


def _short(value, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _encode(value):
    """JSON-safe copy: arrays -> nested lists with NaN as None; dicts and lists recursively."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f":
            return _floats(value)
        return value.tolist()
    if isinstance(value, dict):
        return {str(k): _encode(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_encode(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def _floats(array: np.ndarray) -> list:
    """Nested lists of Python floats, NaN and inf as None (one C pass when all are finite)."""
    finite = np.isfinite(array)
    if finite.all():
        return array.tolist()
    out = array.astype(object)
    out[~finite] = None
    return out.tolist()


def _decode(value) -> np.ndarray:
    return np.array(value, dtype=float)  # None -> nan


def checkpoint_path(out_dir: pathlib.Path, method: str, index: int) -> pathlib.Path:
    return pathlib.Path(out_dir) / CHECKPOINT_DIR / f"{method}_run{index:03d}.json"


def save_checkpoint(out_dir, method: str, index: int, history: History, search) -> None:
    payload = {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "method": method,
        "run": index,
        "history": history.to_json(),
        "search": _encode(search.state_dict()),
    }
    text = json.dumps(payload, allow_nan=False, separators=(",", ":"))
    atomic_write_text(checkpoint_path(out_dir, method, index), text + "\n")


def load_checkpoint(out_dir, method: str, index: int, history: History, search) -> bool:
    """Restore run ``index`` of ``method`` from its checkpoint; False if there is none.

    ``search`` is a fresh search of the run's settings: its state's structure is what the
    checkpoint's must have (module docstring).  A checkpoint that is not such a file is one
    UserInputError line naming it (and how to go on)."""
    path = checkpoint_path(out_dir, method, index)
    if not path.is_file():
        return False
    again = (
        f"delete it to run {method} run {index} again from its seed (the same numbers), or "
        "start a new output folder"
    )
    try:
        payload = read_json(path)
    except UserInputError as error:  # truncated, garbage, not UTF-8: not our atomic writer's
        raise UserInputError(f"checkpoint {error}; {again}") from error
    check_format(payload, CHECKPOINT_FORMAT, CHECKPOINT_VERSION, f"checkpoint {path}")
    if (
        payload.get("method") != method
        or not _is_int(payload.get("run"))
        or payload["run"] != index
    ):
        raise UserInputError(f"checkpoint {path} holds another run")
    try:
        if set(payload) != set(PAYLOAD_KEYS):
            raise ValueError(f"it has keys {sorted(payload)}; expected {list(PAYLOAD_KEYS)}")
        history.load_json(payload["history"])
        template = _encode(search.state_dict())
        stored = _with_added(template, payload["search"])
        _check_like(template, stored)
        search.load_state_dict(stored, history.policies)
    # OverflowError: an integer of the state beyond its C type (an rng state's, numpy's)
    except (KeyError, TypeError, ValueError, OverflowError) as error:
        raise UserInputError(f"checkpoint {path} is damaged ({error}); {again}") from error
    return True


PAYLOAD_KEYS = ("format", "version", "method", "run", "history", "search")


def load_rwr_search(out_dir, index: int):
    """The ``stiffflop_learning.rwr.RWRSearch`` of RWR run ``index`` in an experiment folder, as its
    checkpoint left it (every sample told, the rng state); UserInputError if there is none, or
    if the file is not such a checkpoint (its record as ``History.load_json`` checks it, and
    the search's samples the record's policies)."""
    from stiffflop_learning.rwr import RWRSearch

    path = checkpoint_path(out_dir, "rwr", index)
    if not path.is_file():
        raise UserInputError(f"{path} does not exist: no RWR run {index} in {out_dir}")
    payload = read_json(path)
    check_format(payload, CHECKPOINT_FORMAT, CHECKPOINT_VERSION, f"checkpoint {path}")
    try:
        search = RWRSearch.from_state_dict(payload["search"]["search"])
        record = History(search.policy_dim)
        record.load_json(payload["history"])
    # OverflowError: an integer of the state beyond its C type (an rng state's, numpy's)
    except (KeyError, TypeError, ValueError, OverflowError) as error:
        raise UserInputError(f"checkpoint {path} is damaged ({error})") from error
    if not np.array_equal(search.policies, record.policies):
        raise UserInputError(f"checkpoint {path} is damaged (its search and record differ)")
    return search

"""``History``: every rollout of one run, in order, and its checkpoint file.

A checkpoint is data, never code: JSON with a format name and version that are checked, so
that resuming from a folder someone sent you cannot run anything.  Arrays are written as
nested lists (NaN as null); floats round-trip exactly (JSON keeps ``repr`` precision).
"""

from __future__ import annotations

import json
import pathlib

import numpy as np

from stiffflop_sim.atomic import atomic_write_text
from stiffflop_sim.errors import UserInputError

from .config import check_format, read_json
from .evaluators import Rollout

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
        self.policies = _decode(blob["policies"]).reshape(-1, self.policies.shape[1])
        self.goals = _decode(blob["goals"]).reshape(-1, 9)
        self.rewards = _decode(blob["rewards"]).reshape(-1)
        self.distances = _decode(blob["distances"]).reshape(-1, 3)
        self.ok = np.array(blob["ok"], dtype=bool).reshape(-1)
        self.failures = [(int(i), str(m)) for i, m in blob["failures"]]
        self.best = None  # its record is not saved: the caller re-evaluates if it needs one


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
    """Restore run ``index`` of ``method`` from its checkpoint; False if there is none."""
    path = checkpoint_path(out_dir, method, index)
    if not path.is_file():
        return False
    payload = read_json(path)
    check_format(payload, CHECKPOINT_FORMAT, CHECKPOINT_VERSION, f"checkpoint {path}")
    if payload.get("method") != method or payload.get("run") != index:
        raise UserInputError(f"checkpoint {path} holds another run")
    try:
        history.load_json(payload["history"])
        search.load_state_dict(payload["search"], history.policies)
    except (KeyError, TypeError, ValueError) as error:
        raise UserInputError(f"checkpoint {path} is damaged ({error})") from error
    return True


def load_rwr_search(out_dir, index: int):
    """The ``learning.rwr.RWRSearch`` of RWR run ``index`` in an experiment folder, as its
    checkpoint left it (every sample told, the rng state); UserInputError if there is none."""
    from learning.rwr import RWRSearch

    path = checkpoint_path(out_dir, "rwr", index)
    if not path.is_file():
        raise UserInputError(f"{path} does not exist: no RWR run {index} in {out_dir}")
    payload = read_json(path)
    check_format(payload, CHECKPOINT_FORMAT, CHECKPOINT_VERSION, f"checkpoint {path}")
    try:
        search = RWRSearch.from_state_dict(payload["search"]["search"])
        policies = _decode(payload["history"]["policies"]).reshape(-1, search.policy_dim)
    except (KeyError, TypeError, ValueError) as error:
        raise UserInputError(f"checkpoint {path} is damaged ({error})") from error
    if not np.array_equal(search.policies, policies):
        raise UserInputError(f"checkpoint {path} is damaged (its search and record differ)")
    return search

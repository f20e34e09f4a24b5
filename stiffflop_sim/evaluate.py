"""Evaluators of the octopus-imitation task: policy -> robot tip at t = 0.2, 0.5, 1 -> reward.

A policy theta (36,) is decoded by ``learning.pipeline`` into module variables cc (n_t, K, 3)
on the normalised time grid t in [0, 1]; the movement lasts ``motion_duration`` seconds
(T_motion, default 2 s), so module targets are at times T_motion * t.

- ``PhysicsEvaluator``: a controlled MuJoCo rollout (``simulate.run_trajectory`` with one
  ``CCController`` per process), first held ``settle`` s (unrecorded) at the first target, then
  the movement; the achieved goal is the *measured* tip at T_motion * (0.2, 0.5, 1).
- ``KinematicEvaluator``: the paper's original setting, the tip by constant-curvature kinematics
  of cc (``kinematics.tip_pose``), no physics.

Reward (paper): r = 1/3 sum_t exp(-delta |x_r(t) - x_o(t)|), delta = ``DELTA`` = 100 /m, so
1 mm -> 0.90, 2 mm -> 0.82, 5 mm -> 0.61, 10 mm -> 0.37: the reward still separates policies at
the imitation's ~10 mm and saturates near the 2 mm target without being flat there.

A rollout that raises ``SimulationUnstableError``, a decoding/preparation error, or gives any
non-finite number is a *failed* rollout: reward 0, ``ok=False``, its message recorded, never an
exception.  For the search it still needs a finite goal: ``goal`` is then the CC-kinematic goal
of cc (what it aimed at) or, if cc could not be decoded, NaN (the caller substitutes).

``RolloutPool`` evaluates policies in order, in this process (workers=1) or in a pool of
processes, each of which builds its evaluator once (model, controller) in the Pool initializer.
Rollouts are deterministic (the controller is reset per run) and nothing random runs in the
workers, so results are identical for any number of workers.
"""

from __future__ import annotations

import ctypes
import dataclasses
import multiprocessing
import os

import numpy as np

from learning import pipeline
from learning.rwr import reward_from_distances

from . import kinematics

__all__ = [
    "DELTA",
    "SETTLE",
    "T_MOTION",
    "KinematicEvaluator",
    "PhysicsEvaluator",
    "Rollout",
    "RolloutPool",
    "make_evaluator",
]

T_MOTION = 2.0  # s, duration of the reach (t in [0, 1]); ~the octopus reach's order (1-2 s)
SETTLE = 0.3  # s, unrecorded hold at the first target before the movement starts
DELTA = 100.0  # 1/m, reward bandwidth (module docstring)
TAIL = 0.01  # s simulated past T_motion so the tip at t = 1 is interpolated, not extrapolated


@dataclasses.dataclass
class Rollout:
    """Outcome of one policy: achieved goal (9,) m, tip_path (n_t, 3) m on the t grid,
    distances (3,) m to the octopus goal, reward, ok, message, n_clipped (module targets the
    controller moved to a pressure-feasible one, ``CCController.make_feasible``)."""

    ok: bool
    reward: float
    goal: np.ndarray
    distances: np.ndarray
    tip_path: np.ndarray
    message: str = ""
    n_clipped: int = 0


def _failed(message: str, n_t: int, goal: np.ndarray | None = None) -> Rollout:
    nan3 = np.full(3, np.nan)
    return Rollout(
        ok=False,
        reward=0.0,
        goal=np.full(9, np.nan) if goal is None else goal,
        distances=nan3,
        tip_path=np.full((n_t, 3), np.nan),
        message=message,
    )


class _Evaluator:
    """Common part: desired goal, delta, motion duration; ``evaluate(cc, t) -> Rollout``."""

    name = "base"

    def __init__(self, desired_goal, *, delta: float = DELTA, motion_duration: float = T_MOTION):
        self.desired_goal = np.asarray(desired_goal, dtype=float).copy()
        if self.desired_goal.shape != (9,) or not np.all(np.isfinite(self.desired_goal)):
            raise ValueError(
                f"desired_goal must be a finite (9,) vector; got {self.desired_goal.shape}"
            )
        if not (np.isfinite(delta) and delta > 0):
            raise ValueError(f"delta={delta!r} 1/m; the reward bandwidth must be finite and > 0")
        if not (np.isfinite(motion_duration) and motion_duration > 0):
            raise ValueError(f"motion_duration={motion_duration!r} s must be finite and > 0")
        self.delta = float(delta)
        self.motion_duration = float(motion_duration)

    def settings(self) -> dict:
        return {
            "evaluator": self.name,
            "delta_per_m": self.delta,
            "motion_duration_s": self.motion_duration,
        }

    def setup(self) -> None:
        """Build per-process resources (nothing for the kinematic evaluator)."""

    def _score(self, tip_path: np.ndarray, t: np.ndarray, n_clipped: int = 0) -> Rollout:
        if not np.all(np.isfinite(tip_path)):
            return _failed("non-finite tip position", t.size)
        goal = pipeline.goal_from_tip_path(tip_path, t)
        distances = pipeline.goal_distances(goal, self.desired_goal)
        reward = float(reward_from_distances(distances, self.delta))
        return Rollout(True, reward, goal, distances, tip_path, "", n_clipped)

    @staticmethod
    def kinematic_goal(cc: np.ndarray, t: np.ndarray) -> np.ndarray:
        return pipeline.goal_from_tip_path(kinematics.tip_pose(cc)[0], t)


class KinematicEvaluator(_Evaluator):
    """Tip by constant-curvature kinematics of cc, no physics (the paper's setting)."""

    name = "kinematic"

    def evaluate(self, cc: np.ndarray, t: np.ndarray) -> Rollout:
        tip_path = kinematics.tip_pose(np.asarray(cc, dtype=float))[0]
        return self._score(tip_path, np.asarray(t, dtype=float))


class PhysicsEvaluator(_Evaluator):
    """Controlled MuJoCo rollout; the achieved goal is the measured tip (base frame).

    ``model_path`` defaults to the committed scene; ``timestep`` overrides the model's
    (tests use a too-large one to provoke divergence); ``feasibility`` is the controller's
    projection of infeasible targets (``CCController.make_feasible``: ``"tip"`` keeps the
    requested tip where a feasible shape reaches it, ``"module"`` moves each module alone).
    The model and the ``CCController`` are built once per process by ``setup`` (lazily on
    the first ``evaluate``).
    """

    name = "physics"

    def __init__(
        self,
        desired_goal,
        *,
        delta: float = DELTA,
        motion_duration: float = T_MOTION,
        settle: float = SETTLE,
        model_path=None,
        timestep: float | None = None,
        feasibility: str = "tip",
    ):
        super().__init__(desired_goal, delta=delta, motion_duration=motion_duration)
        if not (np.isfinite(settle) and settle >= 0):
            raise ValueError(f"settle={settle!r} s must be finite and >= 0")
        if timestep is not None and not (np.isfinite(timestep) and timestep > 0):
            raise ValueError(f"timestep={timestep!r} s must be finite and > 0")
        if feasibility not in ("tip", "module"):
            raise ValueError(f"feasibility={feasibility!r}; allowed: 'tip', 'module'")
        self.settle = float(settle)
        self.feasibility = feasibility
        self.model_path = None if model_path is None else str(model_path)
        self.timestep = timestep
        self._model = None
        self._controller = None

    def __getstate__(self):  # ship the settings to workers, not the MuJoCo objects
        state = self.__dict__.copy()
        state["_model"] = state["_controller"] = None
        return state

    def settings(self) -> dict:
        return {
            **super().settings(),
            "settle_s": self.settle,
            "model_path": self.model_path,
            "timestep_s": self.timestep,
            "feasibility": self.feasibility,
        }

    def setup(self) -> None:
        if self._model is not None:
            return
        from . import model as model_module
        from .controller import CCController

        path = model_module.SCENE_XML if self.model_path is None else self.model_path
        self._model = model_module.load_model(path)
        if self.timestep is not None:
            self._model.opt.timestep = self.timestep
        self._controller = CCController(self._model, feasibility=self.feasibility)

    def run(self, cc: np.ndarray, t: np.ndarray):
        """The raw ``RunRecord`` of the rollout (raises what ``run_trajectory`` raises)."""
        from .simulate import run_trajectory

        self.setup()
        return run_trajectory(
            self._model,
            self.motion_duration * np.asarray(t, dtype=float),
            cc,
            duration=self.motion_duration + TAIL,
            controller=self._controller,
            settle=self.settle,
        )

    def evaluate(self, cc: np.ndarray, t: np.ndarray) -> Rollout:
        from .simulate import SimulationUnstableError

        t = np.asarray(t, dtype=float)
        try:
            record = self.run(cc, t)
        except SimulationUnstableError as error:
            return _failed(f"unstable: {error}", t.size, self.kinematic_goal(cc, t))
        except (ValueError, FloatingPointError, np.linalg.LinAlgError) as error:
            return _failed(f"rollout error: {error}", t.size, self.kinematic_goal(cc, t))
        times = self.motion_duration * t
        if not (np.all(np.isfinite(record.tip)) and record.time.size >= 2):
            return _failed("non-finite tip in the record", t.size, self.kinematic_goal(cc, t))
        tip_path = np.stack([np.interp(times, record.time, record.tip[:, i]) for i in range(3)], -1)
        rollout = self._score(tip_path, t, int(record.summary.get("n_clipped_targets", 0)))
        if not rollout.ok:
            rollout.goal = self.kinematic_goal(cc, t)
        return rollout


def make_evaluator(name: str, desired_goal, **kwargs) -> _Evaluator:
    """``"physics"`` or ``"kinematic"`` evaluator."""
    if name == "physics":
        return PhysicsEvaluator(desired_goal, **kwargs)
    if name == "kinematic":
        return KinematicEvaluator(desired_goal, **kwargs)
    raise ValueError(f"evaluator={name!r}; allowed: 'physics', 'kinematic'")


# ---- policy -> rollout, in this process or in workers ----------------------------------
def evaluate_policy(theta: np.ndarray, decoder, evaluator: _Evaluator) -> Rollout:
    """Decode theta to cc and evaluate it; any decoding failure is a failed rollout."""
    try:
        cc = decoder.cc(np.asarray(theta, dtype=float))
    except (ValueError, FloatingPointError, np.linalg.LinAlgError) as error:
        return _failed(f"policy could not be decoded: {error}", decoder.t.size)
    return evaluator.evaluate(cc, decoder.t)


_BLAS_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
_BLAS_SETTERS = (
    "scipy_openblas_set_num_threads64_",
    "scipy_openblas_set_num_threads",
    "openblas_set_num_threads64_",
    "openblas_set_num_threads",
)


def limit_blas_threads(n_threads: int = 1) -> None:
    """Run every loaded OpenBLAS with ``n_threads`` (and child processes, via the environment).

    The rollouts' matrices are tiny (4x4 expm, 3x3 solves): BLAS threads only add overhead and,
    with rollouts already one per core, contention.  Measured on 2 cores while another process
    ran: policy_to_cc 1.49 s per call with OpenBLAS' default threads, 0.016 s with one.
    """
    for name in _BLAS_THREAD_VARS:
        os.environ.setdefault(name, str(n_threads))
    try:
        with open("/proc/self/maps") as maps:
            paths = {line.split()[-1] for line in maps if "openblas" in line and ".so" in line}
    except OSError:
        return
    for path in sorted(paths):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for setter in _BLAS_SETTERS:
            if hasattr(lib, setter):
                getattr(lib, setter)(int(n_threads))
                break


_WORKER: dict = {}


def _init_worker(decoder, evaluator) -> None:
    limit_blas_threads(1)
    evaluator.setup()
    _WORKER["decoder"], _WORKER["evaluator"] = decoder, evaluator


def _work(theta: np.ndarray) -> Rollout:
    return evaluate_policy(theta, _WORKER["decoder"], _WORKER["evaluator"])


class RolloutPool:
    """Evaluate policies in order with ``workers`` processes (1: in this process).

    Use as a context manager; ``map(policies) -> list[Rollout]`` keeps the input order.
    """

    def __init__(self, decoder, evaluator: _Evaluator, workers: int = 1):
        if not (isinstance(workers, int) and workers >= 1):
            raise ValueError(f"workers={workers!r}; must be an int >= 1")
        self.decoder, self.evaluator, self.workers = decoder, evaluator, workers
        self._pool = None

    def __enter__(self) -> RolloutPool:
        limit_blas_threads(1)
        if self.workers > 1:
            context = multiprocessing.get_context("spawn")  # no forked MuJoCo/GL/thread state
            self._pool = context.Pool(
                self.workers, initializer=_init_worker, initargs=(self.decoder, self.evaluator)
            )
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.close()
            self._pool.join()
            self._pool = None

    def map(self, policies) -> list[Rollout]:
        policies = [np.asarray(p, dtype=float) for p in policies]
        if self._pool is None:
            return [evaluate_policy(p, self.decoder, self.evaluator) for p in policies]
        return self._pool.map(_work, policies, chunksize=1)

"""Evaluators of the octopus-imitation task: policy -> robot tip at t = 0.2, 0.5, 1 -> reward.

A policy theta (36,) is decoded (``stiffflop_learning.pipeline.PolicyDecoder``) into module
variables cc (n_t, K, 3) on the normalised time grid t in [0, 1]; the movement lasts
``motion_duration`` seconds, so module targets are at times ``motion_duration * t``.

- ``PhysicsEvaluator``: a controlled MuJoCo rollout (``stiffflop_sim.run.run``, or ``trace``
  without records; one ``CCController`` per process): first ``settle`` s held (unrecorded) at
  the first target, then the movement; the achieved goal is the *measured* tip at the goal
  times, taken from the tip at the control instants (200 Hz), linearly between them.  With
  ``records`` the rollout's ``RunRecord`` travels with its result (for the figures and the
  video); without (``with_records(False)``, what a search's workers use) only the tip at the
  control instants is kept, and the physics runs in C between control updates: the same numbers.
- ``KinematicEvaluator``: the paper's own setting, the tip by constant-curvature kinematics of
  cc (``stiffflop_sim.kinematics.cc.tip_pose``), no physics.

Reward (paper): r = 1/3 sum_t exp(-delta |x_r(t) - x_o(t)|) (``stiffflop_learning.rwr``).

A *failed* rollout (reward 0, ``ok=False``, its message kept) is only one of: an unstable
simulation, an infeasible target (``InfeasibleTargetError``), a policy whose DS-GMR
reproduction is not finite (``pipeline.DecodingError``: it gives no target at all), or a
non-finite tip.  Any other exception is a bug and propagates.  A failed rollout still gives
the search a finite goal: the CC-kinematic goal of what it aimed at, or NaN if nothing
could be decoded (the caller substitutes).
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np

from stiffflop_learning import pipeline
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.rwr_regression import reward_from_distances
from stiffflop_sim.errors import InfeasibleTargetError, SimulationUnstableError
from stiffflop_sim.kinematics import cc as kinematics

__all__ = [
    "KinematicEvaluator",
    "PhysicsEvaluator",
    "Rollout",
    "evaluate_batch",
    "evaluate_policy",
    "make_evaluator",
]


@dataclasses.dataclass
class Rollout:
    """Outcome of one policy: achieved goal (9,) m, tip_path (n_t, 3) m on the t grid,
    distances (3,) m to the octopus goal, reward, ok, message, n_clipped (module targets the
    controller moved to a pressure-feasible one), and the physics ``record`` (a
    ``simulate.RunRecord``; None for kinematic or failed rollouts)."""

    ok: bool
    reward: float
    goal: np.ndarray
    distances: np.ndarray
    tip_path: np.ndarray
    message: str = ""
    n_clipped: int = 0
    record: object = None

    def without_record(self) -> Rollout:
        return dataclasses.replace(self, record=None)


def failed(message: str, n_t: int, goal: np.ndarray | None = None) -> Rollout:
    return Rollout(
        ok=False,
        reward=0.0,
        goal=np.full(9, np.nan) if goal is None else goal,
        distances=np.full(3, np.nan),
        tip_path=np.full((n_t, 3), np.nan),
        message=message,
    )


class _Evaluator:
    """Common part: the desired goal and the reward; ``evaluate(cc, t) -> Rollout``."""

    name = "base"

    def __init__(self, desired_goal, config: ExperimentConfig):
        self.desired_goal = np.asarray(desired_goal, dtype=float).copy()
        if self.desired_goal.shape != (9,) or not np.all(np.isfinite(self.desired_goal)):
            raise ValueError(
                f"desired_goal must be a finite (9,) vector; got {self.desired_goal.shape}"
            )
        self.config = config

    def setup(self) -> None:
        """Build per-process resources (nothing for the kinematic evaluator)."""

    def with_records(self, keep: bool) -> _Evaluator:
        """This evaluator keeping physics records or not (the kinematic one has none)."""
        return self

    def _score(self, tip_path: np.ndarray, t: np.ndarray, n_clipped: int = 0, record=None):
        if not np.all(np.isfinite(tip_path)):
            return failed("non-finite tip position", t.size)
        goal = pipeline.goal_from_tip_path(tip_path, t)
        distances = pipeline.goal_distances(goal, self.desired_goal)
        reward = float(reward_from_distances(distances, self.config.delta))
        return Rollout(True, reward, goal, distances, tip_path, "", n_clipped, record)

    @staticmethod
    def kinematic_goal(cc: np.ndarray, t: np.ndarray) -> np.ndarray:
        return pipeline.goal_from_tip_path(kinematics.tip_pose(cc)[0], t)


class KinematicEvaluator(_Evaluator):
    """Tip by constant-curvature kinematics of cc, no physics (the paper's setting)."""

    name = "kinematic"

    def evaluate(self, cc: np.ndarray, t: np.ndarray) -> Rollout:
        tip_path = kinematics.tip_pose(np.asarray(cc, dtype=float))[0]
        return self._score(tip_path, np.asarray(t, dtype=float))


def experiment_arm(config: ExperimentConfig) -> tuple:
    """(model, controller, scene file) of the experiment's arm: ``config.model_path`` (default
    the shipped scene) with ``config.timestep`` where given, and its ``CCController``
    (``config.feasibility``; a user's model folder's map and limits: ``controller_for``).
    Every physics run of the experiment and its studies (rollouts, primitives, variability)
    is made on this arm by ``experiment_run``."""
    from stiffflop_sim.control.controller import controller_for
    from stiffflop_sim.model import generator as model_module
    from stiffflop_sim.model import resources as resources_module

    path = config.model_path or resources_module.SCENE_XML
    model = model_module.load_model(path)
    if config.timestep is not None:
        model.opt.timestep = config.timestep
    return model, controller_for(model, path, feasibility=config.feasibility), path


def experiment_run(
    arm: tuple,
    config: ExperimentConfig,
    cc: np.ndarray,
    t: np.ndarray,
    *,
    record: bool = True,
    stiffness: np.ndarray | None = None,
    tip_force: np.ndarray | None = None,
):
    """cc (T, K, 3) on the normalised grid t (T,), played on ``arm`` (``experiment_arm``) with
    the experiment's timing and start (``motion_duration``, ``tail``, ``settle``,
    ``initial``), optionally with a jamming schedule (T, K) and a tip load (T, 3) N: the
    ``RunRecord`` (it names its model), or with ``record=False`` the ``ControlTrace``."""
    from stiffflop_sim.run import run, trace

    _, controller, path = arm
    trajectory = experiment_trajectory(config, cc, t, stiffness=stiffness, tip_force=tip_force)
    options = experiment_options(config, path if record else None)
    return (run if record else trace)(controller, trajectory, options)


def experiment_trajectory(config: ExperimentConfig, cc, t, **loads):
    """The ``Trajectory`` of cc (T, K, 3) on the normalised grid t (T,): the movement lasts
    ``config.motion_duration``; ``loads``: ``stiffness`` and ``tip_force`` (or None)."""
    from stiffflop_sim.run import Trajectory

    return Trajectory(config.motion_duration * np.asarray(t, dtype=float), cc, **loads)


def experiment_options(config: ExperimentConfig, model_file=None):
    """The experiment's ``RunOptions``: its duration (the movement and ``tail``), ``settle``
    and ``initial``; ``model_file``, the scene a record names (None: none)."""
    from stiffflop_sim.run import RunOptions

    return RunOptions(
        duration=config.motion_duration + config.tail,
        settle=config.settle,
        initial=config.initial,
        model_file=model_file,
    )


class PhysicsEvaluator(_Evaluator):
    """Controlled MuJoCo rollout; the achieved goal is the measured tip (base frame).

    The model (``config.model_path``, default the shipped scene; ``config.timestep``
    overrides its timestep) and the ``CCController`` (``config.feasibility``) are built once
    per process by ``setup`` (lazily, on the first ``evaluate``).
    """

    name = "physics"

    def __init__(self, desired_goal, config: ExperimentConfig, *, records: bool = True):
        super().__init__(desired_goal, config)
        self.records = bool(records)
        self._model = None
        self._controller = None

    def __getstate__(self):  # ship the settings to workers, not the MuJoCo objects
        state = self.__dict__.copy()
        state["_model"] = state["_controller"] = None
        return state

    def with_records(self, keep: bool) -> PhysicsEvaluator:
        """This evaluator, keeping each rollout's ``RunRecord`` or not (``records``): a search
        needs only the tip at the control instants, ~10 kB instead of ~4 MB to ship back, and
        its physics runs in C between control updates (``stiffflop_sim.run.trace``); the
        numbers are the same to the bit, and a record is one deterministic re-run away."""
        if keep == self.records:
            return self
        other = copy.copy(self)
        other.records = bool(keep)
        return other

    @property
    def model(self):
        self.setup()
        return self._model

    @property
    def controller(self):
        self.setup()
        return self._controller

    def setup(self) -> None:
        if self._model is not None:
            return
        self._model, self._controller, self._model_path = experiment_arm(self.config)

    def run(self, cc: np.ndarray, t: np.ndarray, *, record: bool = True, **loads):
        """The ``RunRecord`` of the rollout, or with ``record=False`` its ``ControlTrace``
        (``experiment_run``; raises what ``stiffflop_sim.run.run`` raises)."""
        self.setup()
        arm = (self._model, self._controller, self._model_path)
        return experiment_run(arm, self.config, cc, t, record=record, **loads)

    def evaluate(self, cc: np.ndarray, t: np.ndarray) -> Rollout:
        t = np.asarray(t, dtype=float)
        try:
            run = self.run(cc, t, record=self.records)
        except (SimulationUnstableError, InfeasibleTargetError) as error:
            return self._scored(cc, t, error)
        return self._scored(cc, t, run)

    def evaluate_many(self, ccs, t: np.ndarray, *, nthread: int = 1) -> list[Rollout]:
        """``[self.evaluate(cc, t) for cc in ccs]``, the same numbers to the bit: without
        records, the rollouts run as one batch (``stiffflop_sim.run.batch.trace_batch``) on
        ``nthread`` threads; with records, one at a time."""
        t = np.asarray(t, dtype=float)
        if self.records:
            return [self.evaluate(cc, t) for cc in ccs]
        from stiffflop_sim.run.batch import trace_batch

        self.setup()
        trajectories = [experiment_trajectory(self.config, cc, t) for cc in ccs]
        options = experiment_options(self.config)
        outcomes = trace_batch(self._controller, trajectories, options, nthread=nthread)
        return [self._scored(cc, t, run) for cc, run in zip(ccs, outcomes, strict=True)]

    def _scored(self, cc: np.ndarray, t: np.ndarray, run) -> Rollout:
        """The rollout of cc from its run (``RunRecord`` or ``ControlTrace``) or the error
        that ended it (a failed rollout, its goal the CC-kinematic one)."""
        if isinstance(run, SimulationUnstableError):
            return failed(f"unstable: {run}", t.size, self.kinematic_goal(cc, t))
        if isinstance(run, InfeasibleTargetError):
            return failed(f"infeasible target: {run}", t.size, self.kinematic_goal(cc, t))
        if self.records:  # the tip at the control instants, as a ControlTrace has it
            spc = self._controller.steps_per_control
            when, tip = run.time[::spc], run.tip[::spc]
        else:
            when, tip = run.time, run.tip
        times = self.config.motion_duration * t
        tip_path = np.stack([np.interp(times, when, tip[:, i]) for i in range(3)], -1)
        record = run if self.records else None
        rollout = self._score(tip_path, t, int(run.summary["n_clipped_targets"]), record)
        if not rollout.ok:
            rollout.goal = self.kinematic_goal(cc, t)
        return rollout


def make_evaluator(config: ExperimentConfig, desired_goal) -> _Evaluator:
    """The evaluator that ``config.evaluator`` names."""
    kind = {"physics": PhysicsEvaluator, "kinematic": KinematicEvaluator}[config.evaluator]
    return kind(desired_goal, config)


def evaluate_policy(theta: np.ndarray, decoder, evaluator: _Evaluator) -> Rollout:
    """Decode theta to cc and evaluate it; a policy that decodes to no target has failed."""
    try:
        cc = decoder.cc(np.asarray(theta, dtype=float))
    except pipeline.DecodingError as error:
        return failed(f"policy could not be decoded: {error}", decoder.t.size)
    return evaluator.evaluate(cc, decoder.t)


def evaluate_batch(policies, decoder, evaluator: _Evaluator, *, nthread: int = 1) -> list[Rollout]:
    """``[evaluate_policy(theta, decoder, evaluator) for theta in policies]`` as a batch:

    - physics: the same numbers to the bit, each policy decoded alone, then the rollouts of
      those that decode as one batch (``PhysicsEvaluator.evaluate_many``, ``nthread``
      threads);
    - kinematic: the stack of ``kinematic_stack.evaluate_policies``, equal to the one at a
      time to round-off (1e-16 m measured), and a policy's numbers the same to the bit
      whatever stack it is in (tested);
    - any other evaluator: one at a time."""
    if type(evaluator) is KinematicEvaluator:
        from stiffflop_learning.experiment.rollouts.kinematic_stack import evaluate_policies

        return evaluate_policies(np.asarray(policies, dtype=float), decoder, evaluator)
    rollouts: list = [None] * len(policies)
    decoded, ccs = [], []
    for i, theta in enumerate(policies):
        try:
            ccs.append(decoder.cc(np.asarray(theta, dtype=float)))
            decoded.append(i)
        except pipeline.DecodingError as error:
            rollouts[i] = failed(f"policy could not be decoded: {error}", decoder.t.size)
    if isinstance(evaluator, PhysicsEvaluator):
        done = evaluator.evaluate_many(ccs, decoder.t, nthread=nthread) if ccs else []
    else:
        done = [evaluator.evaluate(cc, decoder.t) for cc in ccs]
    for i, rollout in zip(decoded, done, strict=True):
        rollouts[i] = rollout
    return rollouts

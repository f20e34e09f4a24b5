"""``StiffFlop/Reach-v0`` as a vector environment whose N arms step as one ``mujoco.batch.Batch``.

``gymnasium.make_vec("StiffFlop/Reach-v0", num_envs=N)`` builds ``BatchedReach`` (the id's
vector entry point; ``vectorization_mode="sync"`` still gives Gymnasium's loop over N single
environments).  Each arm is one of N ``gym_envs.DmEnvAdapter`` environments for what happens
once per episode: the reset (the home keyframe, zero inputs, the target drawn from that
environment's task stream, so ``reset(seed=s)`` seeds arm i with s + i as ``SyncVectorEnv``
does).  What happens at every step is batched:

- the actions (N, 3K), normalised or physical as the single environment's ``action_units``,
  mapped onto the chamber pressures and clipped as ``suite``'s ``before_step`` does, and
  written into the batch's ``ctrl`` rows;
- the physics: ``Batch.step(nstep=n)`` of the control period's n physics steps (8 of 1.25 ms)
  on ``nthread`` C threads, which MuJoCo makes bit-identical to a loop over one ``MjData``
  each at any thread count, with the jamming actuators' group disabled (the arms never jam:
  the same numbers, about 4 % cheaper, ``docs/physics.md`` section 6);
- the observation and the reward from the batch's bound site frames, joint positions and
  inputs, by ``readout``: the single environment's own code, which it runs as a batch of one,
  in the single environment's order and bounds (``observation_slices``).

So arm i gives the observations, rewards and ends of a single environment reset with the
same seed and given the same actions, to the bit (``tests/rl/test_vector.py``).  Episodes end
at the time limit only (truncation, as the single environment); the ended arms reset on the
next ``step`` (``AutoresetMode.NEXT_STEP``, Gymnasium's default), which returns their first
observation with reward 0.

Only the reach task without jamming inputs is batched: ``stiffness_actions`` needs the
jamming lock's state per arm, and ``Press-v0`` the tissue's contact force; both keep
``vectorization_mode="sync"``.
"""

from __future__ import annotations

import copy
import os

import mujoco
import mujoco.batch
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from stiffflop_sim.errors import UserInputError, shown
from stiffflop_sim.model.actuators import JAMMING_GROUP
from stiffflop_sim.rl import readout, suite
from stiffflop_sim.rl.gym_envs import DmEnvAdapter

__all__ = ["BatchedReach"]

_SEED_LIMIT = 2**32


class BatchedReach(VectorEnv):
    """N reach arms on one ``mujoco.batch.Batch`` (module docstring).

    ``num_envs``: N >= 1; ``nthread``: the batch's C threads (default: ``os.cpu_count()``);
    the other keywords are the single environment's (``time_limit``, ``action_units``,
    ``model``, ``environment_kwargs``).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int,
        *,
        task_name: str = "reach",
        nthread: int | None = None,
        **env_kwargs,
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise UserInputError(f"num_envs={shown(num_envs)}; allowed: an integer >= 1")
        if task_name != "reach":
            raise UserInputError(
                f"task {task_name!r} is not batched; use vectorization_mode='sync'"
            )
        if env_kwargs.get("stiffness_actions"):
            raise UserInputError(
                "stiffness_actions=True is not batched (the jamming lock is per arm); use "
                "vectorization_mode='sync'"
            )
        threads = (os.cpu_count() or 1) if nthread is None else nthread
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
            raise UserInputError(f"nthread={shown(nthread)}; allowed: an integer >= 1")
        self.envs = [DmEnvAdapter(task_name, **env_kwargs) for _ in range(num_envs)]
        first = self.envs[0]
        self.num_envs = num_envs
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(first.observation_space, num_envs)
        self.action_space = batch_space(first.action_space, num_envs)
        self.render_mode = None
        self.metadata = {**type(self).metadata, "render_fps": first.metadata["render_fps"]}
        dm_env = first.dm_env
        physics = dm_env.physics
        self._model = physics.model.ptr
        self._layout = layout = physics.layout
        self._n_sub = int(dm_env._n_sub_steps)  # physics steps per control period
        self._step_limit = float(dm_env._step_limit)  # control steps per episode
        # the batch's arms never jam (no stiffness actions): their jamming actuators' group is
        # disabled, the same physics to the bit (``run.simulate.jamming_disabled``), cheaper
        batch_model = copy.copy(self._model)
        if layout.has_jamming:
            batch_model.opt.disableactuator |= 1 << JAMMING_GROUP
        self.batch = mujoco.batch.Batch(batch_model, num_envs, threads)
        self.nthread = threads
        self._qpos, self._ctrl = self.batch.bind("qpos"), self.batch.bind("ctrl")
        self._site_xpos, self._site_xmat = (
            self.batch.bind("site_xpos"),
            self.batch.bind("site_xmat"),
        )
        self._home = self._model.key("home").id
        self._p_max = layout.max_pressure.ravel()  # (3K,) Pa
        self._low, self._high = first.observation_space.low, first.observation_space.high
        self._slices = first.observation_slices
        self._targets = np.zeros((num_envs, 3))
        self._steps = np.zeros(num_envs, dtype=np.int64)
        self._reset_next = np.zeros(num_envs, dtype=bool)
        self._started = False

    # ---- what happens once per episode: the single environments' reset ------------------
    def _reset_arms(self, ids: np.ndarray, seeds, options) -> np.ndarray:
        """Reset the arms ``ids`` (each its own environment's reset, then the batch's rows
        from the same keyframe); their first observations, (len(ids), D)."""
        rows = []
        for i, seed in zip(ids, seeds, strict=True):
            observation, _ = self.envs[i].reset(seed=seed, options=options)
            self._targets[i] = self.envs[i].dm_env.physics.target_position()
            rows.append(observation)
        self.batch.reset(ids=ids, keyframe=np.full(len(ids), self._home))
        self._ctrl[ids] = 0.0  # the task's zero inputs (the keyframe's ctrl is zero too)
        self._steps[ids] = 0
        return np.array(rows)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            if not 0 <= seed <= _SEED_LIMIT - self.num_envs:
                raise UserInputError(
                    f"seed={shown(seed)}; allowed: an integer in [0, 2**32 - num_envs]"
                )
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise UserInputError(f"{len(seeds)} seeds for {self.num_envs} environments")
        observations = self._reset_arms(np.arange(self.num_envs), seeds, options)
        self._reset_next[:] = False
        self._started = True
        return observations, {}

    # ---- what happens at every step: batched --------------------------------------------
    def _pressures(self, actions: np.ndarray) -> np.ndarray:
        """(N, 3K) chamber pressures in Pa from the actions, as the single environment maps
        and ``suite`` clips them."""
        first = self.envs[0]
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != self.action_space.shape:
            raise UserInputError(
                f"actions have shape {actions.shape}; expected {self.action_space.shape}"
            )
        if not np.isfinite(actions).all():
            raise UserInputError("actions have non-finite entries")
        if first.action_units == "normalised":
            share = (np.clip(actions, -1.0, 1.0) + 1.0) / 2.0
            actions = first._action_low + share * (first._action_high - first._action_low)
        return np.clip(actions, 0.0, self._p_max)

    def _observe(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(observations (n, D), rewards (n,)) of the arms ``ids``: ``suite``'s observation
        and reward (``readout``, the single environment's own code with its batch axis),
        flattened and clipped as ``DmEnvAdapter`` does."""
        rows = readout.arm_observation(
            self._layout,
            self._qpos[ids],
            self._ctrl[ids],
            self._site_xpos[ids],
            self._site_xmat[ids],
        )
        rows["target"] = self._targets[ids]
        flat = np.concatenate([rows[name] for name in self._slices], axis=1)
        _, reward = readout.reach_reward(
            rows["tip"], rows["target"], suite.TARGET_TOLERANCE, suite.TARGET_MARGIN
        )
        return np.clip(flat, self._low, self._high), reward

    def step(self, actions):
        if not self._started:
            raise UserInputError("step() before reset(); call reset()")
        n = self.num_envs
        observations = np.empty((n, self.single_observation_space.shape[0]))
        reward = np.zeros(n)
        truncated = np.zeros(n, dtype=bool)
        pressures = self._pressures(actions)
        again = np.flatnonzero(self._reset_next)
        if again.size:  # the arms that ended at the last step start their next episode
            observations[again] = self._reset_arms(again, [None] * again.size, None)
        going = np.flatnonzero(~self._reset_next)
        if going.size:
            lay = self._layout
            ctrl = self._ctrl[going]
            ctrl[:, lay.chamber_ctrl] = pressures[going]
            self._ctrl[going] = ctrl
            self.batch.step(ids=going, nstep=self._n_sub, stage=mujoco.mjtStage.mjSTAGE_POS)
            observations[going], reward[going] = self._observe(going)
            self._steps[going] += 1
            truncated[going] = self._steps[going] >= self._step_limit
        self._reset_next = truncated.copy()
        terminated = np.zeros(n, dtype=bool)
        return observations, reward, terminated, truncated, {}

    def close_extras(self, **kwargs):
        for env in self.envs:
            env.close()

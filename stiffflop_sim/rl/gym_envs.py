"""The suite's tasks as Gymnasium environments: ``StiffFlop/Reach-v0`` and ``StiffFlop/Press-v0``.

Importing this module registers both ids (Gymnasium 1.x has no plugin entry points, so the
import is what registers them)::

    import gymnasium
    import stiffflop_sim.rl.gym_envs  # noqa: F401  (registers StiffFlop/*)

    env = gymnasium.make("StiffFlop/Press-v0", target_force=2.0, stiffness_actions=True)
    # or, without the import: gymnasium.make("stiffflop_sim.rl.gym_envs:StiffFlop/Press-v0")

``DmEnvAdapter`` is a thin adapter over the dm_env task of ``suite``, written here rather than
taken from shimmy to keep the optional dependency to Gymnasium alone:

- keyword options are the task's (``suite.load``'s ``task_kwargs``: ``time_limit``,
  ``stiffness_actions``, ``target_force``, ``model``: a user's arm), plus
  ``environment_kwargs``, ``render_mode`` and ``action_units``; ``random`` is not one:
  seeding goes through ``reset(seed=...)``;
- action (``action_units="normalised"``, the default): a float32 ``Box`` in [-1, 1] per entry,
  mapped linearly onto the dm_env action spec's bounds (-1: 0 Pa, 1: p_max; then -1: v = 0,
  1: v = 1), values outside [-1, 1] clipped; ``action_units="physical"``: the dm_env spec's
  own float64 ``Box`` (Pa, then v in [0, 1]), as ``suite`` takes it (both checkers then advise
  a normalised space, rightly).  ``action_names`` names the entries;
- observation: the task's dict observation flattened into one float64 ``Box``, its entries in
  the dm_env spec's order (``observation_slices`` names the part each takes), in physical
  units (m, rad, N; pressures over p_max), with the finite bounds of ``bounds`` (derived from
  the arm's model: the module docstring there gives each one's source); the observation is
  clipped to them, which no measured episode needed (``docs/rl.md``);
- ``reset(seed=s)`` restarts the task's random state as ``suite.load(..., {"random": s})``
  would, so both APIs replay the same episodes; ``reset()`` continues the stream;
- ``step``: ``terminated`` when dm_env ends the episode with discount 0, ``truncated`` when it
  ends with discount > 0 (the time limit); ``info["discount"]`` is dm_env's discount.

Gymnasium is an optional dependency (``pip install stiffflop-sim[gym]``).
"""

from __future__ import annotations

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as exc:  # the optional extra is missing
    raise ImportError(
        "stiffflop_sim.rl.gym_envs needs Gymnasium: pip install stiffflop-sim[gym]"
    ) from exc

from stiffflop_sim.errors import UserInputError, shown
from stiffflop_sim.rl import suite
from stiffflop_sim.rl.bounds import observation_bounds

__all__ = ["ENV_IDS", "DmEnvAdapter"]

ENV_IDS = {"StiffFlop/Reach-v0": "reach", "StiffFlop/Press-v0": "press"}
RENDER_SIZE = (240, 320)  # px (height, width) of an rgb_array frame: a small preview
RENDER_CAMERA = "perspective"  # the scenes' three-quarter view of the arm
_SEED_LIMIT = 2**32  # numpy.random.RandomState takes seeds in [0, 2**32)
ACTION_UNITS = ("normalised", "physical")  # the ``action_units`` option (module docstring)


class DmEnvAdapter(gymnasium.Env):
    """A ``suite`` task as a ``gymnasium.Env`` (module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": int(round(1 / suite.CONTROL_TIMESTEP))}

    def __init__(
        self,
        task_name: str,
        *,
        render_mode: str | None = None,
        environment_kwargs: dict | None = None,
        action_units: str = "normalised",
        **task_kwargs,
    ):
        if "random" in task_kwargs:
            raise UserInputError(
                "random is not an option of a Gymnasium environment; seed it with reset(seed=...)"
            )
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise UserInputError(f"render_mode={render_mode!r}; allowed: None, 'rgb_array'")
        if action_units not in ACTION_UNITS:
            raise UserInputError(
                f"action_units={action_units!r}; allowed: 'normalised' ([-1, 1]) or 'physical' "
                "(Pa, then v in [0, 1])"
            )
        self.render_mode = render_mode
        self.action_units = action_units
        self.task_name = task_name
        self._env = suite.load(task_name, task_kwargs, environment_kwargs)
        self.metadata = {
            **self.metadata,
            "render_fps": int(round(1.0 / self._env.control_timestep())),
        }
        named = observation_bounds(self._env.physics, self._env.task)
        self.observation_slices: dict[str, slice] = {}
        start = 0
        for name, spec in self._env.observation_spec().items():
            size = int(np.prod(spec.shape))
            self.observation_slices[name] = slice(start, start + size)
            start += size
        low = np.concatenate([named[name][0] for name in self.observation_slices])
        high = np.concatenate([named[name][1] for name in self.observation_slices])
        self.observation_space = spaces.Box(low, high, shape=(start,), dtype=np.float64)
        action = self._env.action_spec()
        self._action_low = np.broadcast_to(action.minimum, action.shape).astype(np.float64)
        self._action_high = np.broadcast_to(action.maximum, action.shape).astype(np.float64)
        if action_units == "physical":
            self.action_space = spaces.Box(self._action_low, self._action_high, dtype=np.float64)
        else:
            self.action_space = spaces.Box(-1.0, 1.0, shape=action.shape, dtype=np.float32)
        self.action_names = tuple(action.name.split("\t"))
        self._ended = True  # step() before the first reset() is refused

    @property
    def dm_env(self):
        """The wrapped ``dm_control.rl.control.Environment`` (physics at ``.physics``)."""
        return self._env

    def _flatten(self, observation) -> np.ndarray:
        flat = np.concatenate(
            [np.asarray(observation[name], np.float64).ravel() for name in self.observation_slices]
        )
        return np.clip(flat, self.observation_space.low, self.observation_space.high)

    def physical_action(self, action) -> np.ndarray:
        """``action`` in the units ``suite`` takes (Pa, then v): the normalised one mapped
        from [-1, 1] (clipped to it) onto the spec's bounds, a physical one as it is."""
        action = np.asarray(action, dtype=np.float64)
        if self.action_units == "physical":
            return action  # the task checks its shape and values
        if action.shape != self.action_space.shape:
            raise UserInputError(
                f"action has shape {action.shape}; expected {self.action_space.shape}: "
                f"{', '.join(self.action_names)}, each in [-1, 1]"
            )
        if not np.isfinite(action).all():
            raise UserInputError(f"action {action.tolist()} has non-finite entries")
        share = (np.clip(action, -1.0, 1.0) + 1.0) / 2.0
        return self._action_low + share * (self._action_high - self._action_low)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None and not (
            isinstance(seed, (int, np.integer)) and 0 <= seed < _SEED_LIMIT
        ):
            raise UserInputError(f"seed={shown(seed)}; allowed: an integer in [0, 2**32)")
        super().reset(seed=seed)
        if seed is not None:
            self._env.task.reseed(int(seed))
        step = self._env.reset()
        self._ended = False
        return self._flatten(step.observation), {}

    def step(self, action):
        if self._ended:
            raise UserInputError("step() after the episode ended (or before reset()); call reset()")
        step = self._env.step(self.physical_action(action))
        ended = step.last()
        self._ended = ended
        discount = float(step.discount)
        terminated = bool(ended and discount == 0.0)
        truncated = bool(ended and discount > 0.0)
        return (
            self._flatten(step.observation),
            float(step.reward),
            terminated,
            truncated,
            {"discount": discount},
        )

    def render(self):
        """An (H, W, 3) uint8 frame of the ``perspective`` camera (render_mode "rgb_array")."""
        if self.render_mode != "rgb_array":
            return None
        height, width = RENDER_SIZE
        return self._env.physics.render(height=height, width=width, camera_id=RENDER_CAMERA)

    def close(self):
        self._env.close()


# the tasks whose ``make_vec`` steps every arm in one ``mujoco.batch.Batch``
VECTOR_ENTRY_POINTS = {"StiffFlop/Reach-v0": "stiffflop_sim.rl.vector:BatchedReach"}


def _register() -> None:
    for env_id, task_name in ENV_IDS.items():
        gymnasium.register(
            id=env_id,
            entry_point=f"{__name__}:DmEnvAdapter",
            vector_entry_point=VECTOR_ENTRY_POINTS.get(env_id),
            kwargs={"task_name": task_name},
        )


_register()

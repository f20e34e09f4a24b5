"""STIFF-FLOP tasks in the dm_control suite style (``Physics`` + ``Task`` + factory).

Tasks are registered by name in ``SUITE`` (a dm_control ``containers.TaggedTasks``), so tools
can list them (``ALL_TASKS``, ``BENCHMARKING``) and build one by name::

    env = suite.load("press", task_kwargs={"random": 0, "target_force": 2.0})

The model comes from ``get_model_and_assets`` (the packaged scene and the robot it includes),
so no task depends on the working directory.  Gymnasium users: ``stiffflop_sim.rl.gym_envs``.

Actions (both tasks): (3K,) chamber pressures in Pa, module-major (m1_chamber0..2,
m2_...), in [0, p_max]; with the task option ``stiffness_actions=True``, K more entries
follow, the jamming input v in [0, 1] of each module (``m1_stiffness``, ...): k(v) = 1 +
(k_max - 1) v (``params.JammingParams``), the module's shape locked where v rose from 0
(``jamming.JamLock``), released at v = 0.  The spec's ``name`` lists the entries, tab
separated.  Actions outside the bounds are clipped to them (as the valves would); a non-finite
action or a wrong shape is a ``UserInputError`` (a ValueError).

Observations common to both (robot base frame): ``module_states`` [L, alpha, beta] per module
(3K,), ``tip`` (3,) m, ``pressures`` (3K,) the applied chamber pressures over p_max, in [0, 1];
with stiffness actions also ``stiffness`` (K,), the applied v.

``reach`` (tagged ``benchmarking``, scene ``scene.xml``): bring the robot tip (site
``m{K}_tip``) to a target tip, shown by the mocap body ``tip_target``.

- Targets: per module, L ~ U[L0, 1.8 L0], alpha ~ U[-pi, pi), beta ~ U[0, 2 pi/3]
  (the paper's workspace), kept only if the chamber pressures that hold that shape
  at rest, chamber map + gravity load (``CCController``'s feed-forward), all lie in
  [0.05, 0.95] p_max; the target tip is the CC tip ``kinematics.tip_pose(cc)``. So
  every target is statically reachable with some headroom. Rejection sampling from
  ``Task.random``: the same seed gives the same targets.
- Observation: the common ones and ``target`` (3,) m.
- Reward: ``rewards.tolerance(|tip - target|, bounds=(0, 2 mm), margin=20 mm)``,
  Gaussian: 1 within 2 mm, 0.1 at 22 mm, in [0, 1].

``press`` (scene ``tissue.xml``): reach the tissue below the arm and hold a normal contact
force F within +-10 % of ``target_force`` T (N).

- Start: the home pose with every bending hinge tilted by U[-0.01, 0.01] rad from
  ``Task.random`` (a seed-dependent imperfection; the tip starts about 20 mm above the tissue).
- Observation: the common ones, ``contact_force`` (3,) N, the net force the tissue exerts on the
  arm (base frame; its z axis points down, so a press reads negative z), and ``target_force``
  (1,) N.
- Reward: ``rewards.tolerance((F - T) / T, bounds=(-0.1, 0.1), margin=0.5)``, Gaussian: 1
  inside +-10 %, 0.1 at -60 % and +60 %; F is the force along the tissue surface's normal.
- ``target_force`` must lie in (0, F_hold / 1.1]: F_hold is the largest normal force the arm
  held straight in a short closed-loop probe (``measure_holdable_force``), so the whole band
  lies below it; a larger target is refused with ``UserInputError`` naming that range.
"""

from __future__ import annotations

import collections
import functools
import inspect
import pathlib

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.rl import control
from dm_control.suite import base
from dm_control.utils import containers, rewards
from dm_env import specs

from stiffflop_sim.control.controller import CCController, controller_for
from stiffflop_sim.control.jamming import JamLock
from stiffflop_sim.errors import UserInputError, shown
from stiffflop_sim.kinematics import cc as kinematics
from stiffflop_sim.model.generator import scene_path
from stiffflop_sim.model.resources import ROBOT_XML
from stiffflop_sim.physics.layout import ArmLayout
from stiffflop_sim.physics.model_folder import scene_file
from stiffflop_sim.rl import readout

__all__ = [
    "ALL_TASKS",
    "BENCHMARKING",
    "CONTROL_TIMESTEP",
    "DEFAULT_TARGET_FORCE",
    "DEFAULT_TIME_LIMIT",
    "FORCE_TOLERANCE",
    "SUITE",
    "Physics",
    "Press",
    "Reach",
    "force_reward",
    "get_model_and_assets",
    "holdable_force",
    "load",
    "measure_holdable_force",
    "press",
    "reach",
]

SUITE = containers.TaggedTasks()

DEFAULT_TIME_LIMIT = 5.0  # s per episode
CONTROL_TIMESTEP = 0.01  # s: 100 Hz agent, 8 physics steps of 1.25 ms
TARGET_TOLERANCE = 0.002  # m, full reward within this distance
TARGET_MARGIN = 0.02  # m, reward falls to 0.1 this far beyond the tolerance
_MAX_TARGET_DRAWS = 10_000
# press: a gentle press, below the 1.4 N that the press demo holds
# (``trajectory.demo_trajectory("press")``), so the default is reachable with room to spare
DEFAULT_TARGET_FORCE = 1.0  # N
FORCE_TOLERANCE = 0.1  # relative: full reward within +-10 % of the target (the task, issue 11)
FORCE_MARGIN = 0.5  # relative: the reward falls to 0.1 this far beyond the tolerance
# press start: a per-hinge tilt, small enough that the arm starts nearly straight above the
# tissue, large enough that no two seeds start alike
INITIAL_HINGE_TILT = 0.01  # rad
# the holdable-force probe (``measure_holdable_force``; docs/constants.md#rl-suite)
PROBE_DEPTH_STEP = 0.004  # m of asked indentation per level: the press demo's depth
# s per level, 0.1 s to move and 0.9 s to hold: an overloaded straight press buckles slowly
# (its lateral drift grows over tenths of a second), so shorter holds overstate the force
PROBE_LEVEL_TIME = 1.0
PROBE_MOVE_TIME = 0.1  # s
# lateral tip offset beyond which the straight press counts as buckled: 2 % of the straight
# arm's 0.1 m, large enough to measure the buckling load, not drift (docs/constants.md#rl-suite)
STRAIGHT_TOLERANCE = 0.002  # m


class Physics(dm_mujoco.Physics):
    """dm_control Physics with named read-outs of the arm, all in the robot base frame."""

    @property
    def layout(self) -> ArmLayout:
        """Indices of the arm in this model (rebuilt if the model is reloaded)."""
        cached = getattr(self, "_arm_layout", None)
        if cached is None or cached.model is not self.model.ptr:
            cached = self._arm_layout = ArmLayout(self.model.ptr)
        return cached

    def _base(self) -> tuple[np.ndarray, np.ndarray]:
        return self.layout.base_frame(self.data.ptr)

    def tip_position(self) -> np.ndarray:
        """Tip (3,) m."""
        return self.layout.tip_position(self.data.ptr)

    def tip_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Tip position (3,) m and orientation (3, 3), R_base^T R_tip."""
        _, rot = self._base()
        tip_rot = self.data.ptr.site_xmat[self.layout.tip_site].reshape(3, 3)
        return self.tip_position(), rot.T @ tip_rot

    def module_states(self) -> np.ndarray:
        """Measured [L, alpha, beta] per module, (K, 3)."""
        return self.layout.module_states(self.data.ptr)

    def chamber_pressures(self) -> np.ndarray:
        """Commanded chamber pressures (K, 3) Pa (``data.ctrl``, within ctrlrange)."""
        return self.layout.pressures_from_ctrl(self.data.ctrl)

    def max_pressures(self) -> np.ndarray:
        """p_max per chamber (K, 3) Pa, from the actuators' ctrlrange."""
        return self.layout.max_pressure

    def stiffness_inputs(self) -> np.ndarray:
        """The applied jamming inputs v (K,) in [0, 1]: the jam gain ctrl k(v) - 1 over
        k_max - 1 (zeros for a model without jamming)."""
        layout = self.layout
        if not layout.has_jamming:
            return np.zeros(layout.n_modules)
        return self.data.ctrl[layout.jam_gain[:, 0]] / (layout.max_stiffness_ratio - 1.0)

    def contact_force(self) -> np.ndarray:
        """Net force (3,) N the tissue exerts on the arm, base frame (tissue scene only)."""
        sensor = self.layout.contact_sensor
        if sensor is None:
            raise UserInputError("this model has no tip_contact_force sensor (the tissue scene)")
        _, rot = self._base()
        return rot.T @ self.data.sensordata[sensor]

    def normal_force(self) -> float:
        """The contact force along the tissue surface's outward normal, N (>= 0 in a press)."""
        site = self.model.name2id("tissue_surface", "site")
        normal = self.data.site_xmat[site].reshape(3, 3)[:, 2]  # world
        _, rot = self._base()
        return float((rot @ self.contact_force()) @ normal)

    def target_position(self) -> np.ndarray:
        """The mocap ``tip_target`` (3,) m."""
        origin, rot = self._base()
        return rot.T @ (self.data.mocap_pos[self._target_mocap()] - origin)

    def set_target_position(self, target: np.ndarray) -> None:
        """Move the mocap ``tip_target`` to ``target`` (3,) m; x_w = o + R x_b."""
        origin, rot = self._base()
        self.data.mocap_pos[self._target_mocap()] = origin + rot @ np.asarray(target, float)

    def tip_to_target(self) -> np.ndarray:
        """target - tip (3,) m."""
        return self.target_position() - self.tip_position()

    def tip_to_target_distance(self) -> float:
        """|target - tip| m."""
        return float(np.linalg.norm(self.tip_to_target()))

    def _target_mocap(self) -> int:
        body = self.model.name2id("tip_target", "body")
        return int(self.model.body_mocapid[body])


def sample_target(controller: CCController, random: np.random.RandomState):
    """A feasible module target cc (K, 3) and its tip (3,), by rejection sampling.

    Candidates are drawn in the workspace L0 <= L <= 1.8 L0, beta <= 2 pi/3 and kept
    when the rest pressures (chamber map + gravity) lie in [margin, 1 - margin] p_max.
    """
    rest = controller.map.rest_length  # (K,)
    p_max = controller.map.max_pressure  # (K, 3)
    margin = controller.gains.pressure_margin * p_max
    k = rest.size
    for _ in range(_MAX_TARGET_DRAWS):
        cc = np.empty((k, 3))
        cc[:, 0] = random.uniform(rest, (1.0 + kinematics.MAX_ELONGATION) * rest)
        cc[:, 1] = random.uniform(-np.pi, np.pi, size=k)
        cc[:, 2] = random.uniform(0.0, kinematics.MAX_BETA, size=k)
        pressures = controller.map.pressures(kinematics.bending_vector(cc))
        if np.any(pressures < margin) or np.any(pressures > p_max - margin):
            continue  # infeasible without gravity already: skip the costlier check
        pressures = pressures + controller.gravity_pressures(cc)
        if np.all(pressures >= margin) and np.all(pressures <= p_max - margin):
            tip, _ = kinematics.tip_pose(cc)
            return cc, tip
    raise RuntimeError(f"no feasible target in {_MAX_TARGET_DRAWS} draws; check the model")


def force_reward(normal_force: float, target_force: float) -> float:
    """The press reward in [0, 1] for a normal force (N) against the target (N): Gaussian
    ``rewards.tolerance`` on the relative error, 1 inside +-``FORCE_TOLERANCE``."""
    error = (normal_force - target_force) / target_force
    return float(
        rewards.tolerance(error, bounds=(-FORCE_TOLERANCE, FORCE_TOLERANCE), margin=FORCE_MARGIN)
    )


class _ArmTask(base.Task):
    """What both tasks share: the action vector (chamber pressures, optionally the jamming
    inputs), the arm's observations, and re-seeding.

    The jamming lock (``JamLock``: which modules are locked and at which joint positions) is
    the one piece of state kept here, as it is not in ``physics``; each episode resets it.
    """

    def __init__(self, random=None, *, stiffness_actions: bool = False):
        """``random``: a ``numpy.random.RandomState``, an int seed, or None (dm_control)."""
        if not isinstance(stiffness_actions, bool):
            raise UserInputError(f"stiffness_actions={stiffness_actions!r}; allowed: True or False")
        super().__init__(random=random)
        self.stiffness_actions = stiffness_actions
        self._controllers: dict[int, CCController] = {}  # per model: derived, not state
        self._lock: JamLock | None = None
        # the scene file of a user's arm (``model=`` of the task factories), whose model folder
        # gives the controller its map and limits (``controller_for``); None: the packaged arm
        self.model_file: pathlib.Path | None = None

    def reseed(self, seed: int) -> None:
        """Restart the task's random stream from ``seed``, as ``random=seed`` at construction
        would (so a Gymnasium ``reset(seed=...)`` replays a dm_env run)."""
        self._random = np.random.RandomState(seed)

    def _controller(self, physics: Physics) -> CCController:
        model = physics.model.ptr
        ctl = self._controllers.get(id(model))
        if ctl is None or ctl.model is not model:
            ctl = self._controllers[id(model)] = controller_for(model, self.model_file)
        return ctl

    def _jam_lock(self, physics: Physics) -> JamLock:
        if self._lock is None or self._lock.layout is not physics.layout:
            self._lock = JamLock(physics.layout)
        return self._lock

    def initialize_episode(self, physics: Physics) -> None:
        """Home pose (straight, at rest), zero inputs, the jamming released."""
        physics.reset(keyframe_id=physics.model.name2id("home", "key"))
        physics.data.ctrl[:] = 0.0
        self._jam_lock(physics).reset()
        super().initialize_episode(physics)

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        layout = physics.layout
        names = [physics.model.id2name(i, "actuator") for i in layout.actuators.ravel()]
        minimum = np.zeros(layout.actuators.size)
        maximum = layout.max_pressure.ravel()
        if self.stiffness_actions:
            names += [f"m{i}_stiffness" for i in range(1, layout.n_modules + 1)]
            minimum = np.concatenate([minimum, np.zeros(layout.n_modules)])
            maximum = np.concatenate([maximum, np.ones(layout.n_modules)])
        return specs.BoundedArray(
            shape=minimum.shape,
            dtype=float,
            minimum=minimum,
            maximum=maximum,
            name="\t".join(names),
        )

    def before_step(self, action, physics: Physics) -> None:
        layout = physics.layout
        n_chambers = layout.actuators.size
        size = n_chambers + (layout.n_modules if self.stiffness_actions else 0)
        action = np.asarray(action, dtype=float)
        if action.shape != (size,):
            what = " and K stiffness inputs in [0, 1]" if self.stiffness_actions else ""
            raise UserInputError(
                f"action has shape {action.shape}; expected ({size},): chamber pressures in "
                f"Pa{what}"
            )
        if not np.isfinite(action).all():
            raise UserInputError(f"action {action.tolist()} has non-finite entries")
        pressures = np.clip(action[:n_chambers], 0.0, layout.max_pressure.ravel())
        ctrl = layout.ctrl_from_pressures(pressures.reshape(-1, 3))
        if self.stiffness_actions:
            stiffness = np.clip(action[n_chambers:], 0.0, 1.0)
            lock = self._jam_lock(physics)
            lock.update(physics.data.ptr.qpos, stiffness, np.zeros((layout.n_modules, 3)))
            lock.write(ctrl)
        physics.set_control(ctrl)

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        """The arm's observation (``readout.arm_observation``, a batch of one: the vector
        environment computes it for its N arms with the same code)."""
        data = physics.data
        rows = readout.arm_observation(
            physics.layout,
            data.qpos[None],
            data.ctrl[None],
            data.site_xpos[None],
            data.site_xmat[None],
        )
        obs = collections.OrderedDict()
        obs["module_states"] = rows["module_states"][0]
        obs["tip"] = rows["tip"][0]
        obs["pressures"] = rows["pressures"][0]
        if self.stiffness_actions:
            obs["stiffness"] = physics.stiffness_inputs()
        return obs


class Reach(_ArmTask):
    """Bring the tip to a random feasible target tip by commanding chamber pressures."""

    def initialize_episode(self, physics: Physics) -> None:
        """Home pose, zero pressures, a new target."""
        super().initialize_episode(physics)
        _, tip = sample_target(self._controller(physics), self.random)
        physics.set_target_position(tip)

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        obs = super().get_observation(physics)
        obs["target"] = physics.target_position()
        return obs

    def get_reward(self, physics: Physics) -> float:
        """``rewards.tolerance`` of the tip's distance to the target (``readout.reach_reward``,
        a batch of one, as the vector environment computes it)."""
        data = physics.data
        tip = readout.to_base(
            data.site_xpos[None],
            data.site_xmat[None],
            physics.layout,
            data.site_xpos[None, physics.layout.tip_site],
        )
        target = physics.target_position()[None]
        _, reward = readout.reach_reward(tip, target, TARGET_TOLERANCE, TARGET_MARGIN)
        return float(reward[0])


class Press(_ArmTask):
    """Press the tissue with a normal force within +-10 % of ``target_force`` (N)."""

    def __init__(self, target_force: float, random=None, *, stiffness_actions: bool = False):
        super().__init__(random=random, stiffness_actions=stiffness_actions)
        self.target_force = float(target_force)

    def initialize_episode(self, physics: Physics) -> None:
        """Home pose with a small random tilt of every bending hinge, zero inputs."""
        super().initialize_episode(physics)
        layout = physics.layout
        hinges = np.concatenate([layout.bend_x_qpos.ravel(), layout.bend_y_qpos.ravel()])
        tilt = self.random.uniform(-INITIAL_HINGE_TILT, INITIAL_HINGE_TILT, size=hinges.size)
        with physics.reset_context():
            physics.data.qpos[hinges] = tilt

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        obs = super().get_observation(physics)
        obs["contact_force"] = physics.contact_force()
        obs["target_force"] = np.array([self.target_force])
        return obs

    def get_reward(self, physics: Physics) -> float:
        return force_reward(physics.normal_force(), self.target_force)


def get_model_and_assets(scene: str = "default") -> tuple[str, dict[str, bytes]]:
    """The XML of ``scene`` (``"default"`` or ``"tissue"``) and the files it includes
    (``stiffflop.xml``), from the package data."""
    return scene_path(scene).read_text(), {ROBOT_XML.name: ROBOT_XML.read_bytes()}


def measure_holdable_force(model: mujoco.MjModel, model_file=None) -> float:
    """The largest normal force (N) the arm holds straight against the tissue, measured.

    ``CCController`` asks the straight arm for deeper and deeper indentation,
    ``PROBE_DEPTH_STEP`` more per level of ``PROBE_LEVEL_TIME`` s; a level counts while the tip
    stays within ``STRAIGHT_TOLERANCE`` of the axis (beyond that the arm is buckling) and the
    asked length is in the workspace.  Returns the mean normal force over the last hold that
    stayed straight (0 if none did).  Why measured, not sum(A) p_max per module: the
    slender arm buckles long before its chambers' axial force is spent.
    """
    controller = controller_for(model, model_file)  # a user's folder: its map and limits
    layout = controller.layout
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    k = layout.n_modules
    site = model.site("tissue_surface").id
    origin, rot = layout.base_frame(data)
    surface = float((rot.T @ (data.site_xpos[site] - origin))[2])  # m below the mount
    rest = layout.rest_length
    longest = (1.0 + kinematics.MAX_ELONGATION) * rest
    levels = int((longest.sum() - surface) // PROBE_DEPTH_STEP)
    times, lengths = [0.0], [surface * rest / rest.sum()]  # level 0: the tip on the surface
    for level in range(1, levels + 1):
        depth = surface + level * PROBE_DEPTH_STEP
        times += [level * PROBE_LEVEL_TIME, level * PROBE_LEVEL_TIME + PROBE_MOVE_TIME]
        lengths += [lengths[-1], depth * rest / rest.sum()]
    cc = np.zeros((len(times), k, 3))
    cc[:, :, 0] = np.array(lengths)
    ref = controller.prepare(
        np.array(times), cc, (levels + 1) * PROBE_LEVEL_TIME, start=layout.bending_states(data)
    )
    steps = controller.steps_per_control
    per_level = int(round(PROBE_LEVEL_TIME / controller.control_period))
    move = int(round(PROBE_MOVE_TIME / controller.control_period))
    held, forces = 0.0, []
    for n in range((levels + 1) * per_level):
        level, phase = divmod(n, per_level)
        controller.update(data, ref, n)
        mujoco.mj_step(model, data, nstep=steps)
        if level == 0:
            continue  # the approach: from home onto the surface
        if np.hypot(*layout.tip_position(data)[:2]) > STRAIGHT_TOLERANCE:
            break
        if phase >= move:
            normal = data.site_xmat[site].reshape(3, 3)[:, 2]  # world
            forces.append(float(data.sensordata[layout.contact_sensor] @ normal))
        if phase == per_level - 1:
            held, forces = float(np.mean(forces)), []
    return held


@functools.lru_cache(maxsize=8)
def holdable_force(model_file: pathlib.Path | None = None) -> float:
    """``measure_holdable_force`` on the tissue scene (the packaged one, or the file
    ``model_file`` of a user's arm), measured once per process and file."""
    if model_file is None:
        xml, assets = get_model_and_assets("tissue")
        return measure_holdable_force(mujoco.MjModel.from_xml_string(xml, assets))
    return measure_holdable_force(mujoco.MjModel.from_xml_path(str(model_file)), model_file)


def _scene_file(model, scene: str) -> pathlib.Path | None:
    """The scene file of ``model=`` (a model folder: its ``scene``; a scene file: itself)."""
    return None if model is None else scene_file(model, scene).resolve()


def _environment(scene, task, time_limit, environment_kwargs) -> control.Environment:
    if task.model_file is None:
        physics = Physics.from_xml_string(*get_model_and_assets(scene))
    else:
        physics = Physics.from_xml_path(str(task.model_file))
    kwargs = {"control_timestep": CONTROL_TIMESTEP, **(environment_kwargs or {})}
    return control.Environment(physics, task, time_limit=time_limit, **kwargs)


@SUITE.add("benchmarking")
def reach(
    time_limit: float = DEFAULT_TIME_LIMIT,
    random=None,
    stiffness_actions: bool = False,
    environment_kwargs: dict | None = None,
    model=None,
) -> control.Environment:
    """The reach task on the committed scene, as a dm_env ``Environment``; ``model``: a
    user's arm instead (a model folder, ``stiffflop model --params F --out DIR``, or a scene
    file)."""
    task = Reach(random=random, stiffness_actions=stiffness_actions)
    task.model_file = _scene_file(model, "default")
    return _environment("default", task, time_limit, environment_kwargs)


@SUITE.add()
def press(
    time_limit: float = DEFAULT_TIME_LIMIT,
    random=None,
    target_force: float = DEFAULT_TARGET_FORCE,
    stiffness_actions: bool = False,
    environment_kwargs: dict | None = None,
    model=None,
) -> control.Environment:
    """The press task on the tissue scene, as a dm_env ``Environment``; a ``target_force``
    outside (0, F_hold / 1.1] N is a ``UserInputError`` (module docstring); ``model``: a
    user's arm instead (a model folder: its ``tissue.xml``, or a tissue scene file)."""
    model_file = _scene_file(model, "tissue")
    try:
        force = float(target_force)
    except (TypeError, ValueError):
        force = float("nan")
    if not (np.isfinite(force) and force > 0):
        raise UserInputError(f"target_force={shown(target_force)} N; allowed: a finite force > 0 N")
    held = holdable_force(model_file)
    top = held / (1.0 + FORCE_TOLERANCE)
    if force > top:
        raise UserInputError(
            f"target_force={force:g} N is more than the arm can hold; allowed: 0 < "
            f"target_force <= {top:.2f} N (the straight arm held {held:.2f} N "
            "before buckling; the +10 % band must fit below that)"
        )
    task = Press(force, random=random, stiffness_actions=stiffness_actions)
    task.model_file = model_file
    return _environment("tissue", task, time_limit, environment_kwargs)


ALL_TASKS = tuple(SUITE)  # task names, in registration order
BENCHMARKING = tuple(SUITE.tagged("benchmarking"))


def load(
    task_name: str, task_kwargs: dict | None = None, environment_kwargs: dict | None = None
) -> control.Environment:
    """The task ``task_name`` of ``SUITE`` as a dm_env ``Environment`` (dm_control's ``load``).

    ``task_kwargs`` go to the task factory (``reach``: ``time_limit``, ``random``,
    ``stiffness_actions``, ``model`` (a user's arm: a model folder or a scene file); ``press``:
    those and ``target_force``); ``environment_kwargs`` to
    ``dm_control.rl.control.Environment``. A name or keyword the suite does not know is a
    ``UserInputError`` that lists what is allowed.
    """
    if not isinstance(task_name, str) or task_name not in SUITE:
        raise UserInputError(
            f"task_name={task_name!r} is not a STIFF-FLOP task; allowed: {', '.join(SUITE)}"
        )
    factory = SUITE[task_name]
    task_kwargs = dict(task_kwargs or {})
    allowed = [
        name for name in inspect.signature(factory).parameters if name != "environment_kwargs"
    ]
    unknown = sorted(set(task_kwargs) - set(allowed))
    if unknown:
        raise UserInputError(
            f"task_kwargs {unknown} are not options of the task {task_name!r}; "
            f"allowed: {', '.join(allowed)}"
        )
    if environment_kwargs is not None:
        task_kwargs["environment_kwargs"] = environment_kwargs
    return factory(**task_kwargs)

"""The imitation task for a config: the robot's limits, the demonstration, its goal.

The robot's limits come from ``stiffflop_sim.params`` (the one source of robot numbers) for
``config.n_modules`` identical modules, or from the ``params.toml`` of the user's model folder
that ``config.model_path`` lies in (``arm_params``; ``model_settings`` turns ``--model`` into
the config's ``model_path`` and ``n_modules``); the numerical core (``stiffflop_learning.pipeline``)
receives them as ``RobotLimits``.  The demonstration is ``config.demo`` (a built-in motion or the
user's recording, ``ExperimentConfig.demo_recording``) scaled to ``config.robot_length``; it depends
only on that, the module count and the DS-GMR settings, so it is built once per process and setting
(``demonstration``), as is the 24-Gaussian reproduction figure and the goals' distance to the
robot's workspace (``goal_workspace``).  The first two are computed with one BLAS thread: a GMM fit
whose reductions are split over another number of threads rounds differently, and the experiment's
numbers must not depend on the machine.
"""

from __future__ import annotations

from threadpoolctl import threadpool_limits

from stiffflop_learning import pipeline
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_sim.params import DEFAULT, RobotParams

__all__ = [
    "arm_params",
    "demonstration",
    "goal_workspace",
    "reproduction_error",
    "model_settings",
    "robot_limits",
]


def robot_limits(params: RobotParams = DEFAULT) -> pipeline.RobotLimits:
    """The workspace limits of ``params`` as the numerical core takes them."""
    module = params.module
    return pipeline.RobotLimits(
        n_modules=params.n_modules,
        rest_length=module.rest_length,
        max_elongation=module.max_elongation,
        max_beta=module.max_beta,
    )


def arm_params(config: ExperimentConfig) -> RobotParams:
    """The parameters of the config's arm: those of the model folder ``config.model_path``
    lies in, where it has a ``params.toml`` (a user's arm, ``stiffflop model --params``), else
    the default module's, ``config.n_modules`` of them."""
    if config.model_path is not None:
        from stiffflop_sim.physics.model_folder import ModelFolder

        folder = ModelFolder.of_scene(config.model_path)
        if folder is not None:
            return folder.params
    return DEFAULT.replace(n_modules=config.n_modules)


def model_settings(where, n_modules: int | None = None) -> dict:
    """{"model_path", "n_modules"} of ``--model where`` (a scene file, or a model folder: its
    scene.xml), the module count read from the model; ``n_modules`` given (``--modules``) must
    be that count."""
    from stiffflop_sim.errors import UserInputError
    from stiffflop_sim.model import generator
    from stiffflop_sim.physics.layout import ArmLayout
    from stiffflop_sim.physics.model_folder import scene_file

    scene = scene_file(where)
    count = ArmLayout(generator.load_model(scene)).n_modules
    if n_modules is not None and n_modules != count:
        raise UserInputError(f"--modules {n_modules}, but --model {where} has {count} modules")
    return {"model_path": str(scene.resolve()), "n_modules": count}


def _robot(config: ExperimentConfig) -> pipeline.RobotLimits:
    return robot_limits(arm_params(config))


def _demo_key(config: ExperimentConfig) -> tuple:
    """What the demonstration depends on: a recording by its content (not its path)."""
    return (
        config.demo_sha256 or config.demo,
        config.n_modules,
        config.model_path,  # a user's arm may have other limits (``arm_params``)
        config.robot_length,
        config.n_components,
        config.dsgmr_kp,
        config.channel_std,
        config.gmm_seed,
    )


_CACHE_SIZE = 4  # settings kept per cache: a process rarely uses more
_DEMOS: dict = {}
_REPRODUCTION: dict = {}
_WORKSPACE: dict = {}


def _cached(cache: dict, key, compute):
    """``cache[key]``, computed by ``compute()`` on a miss; the oldest entry goes beyond
    ``_CACHE_SIZE``."""
    if key not in cache:
        if len(cache) >= _CACHE_SIZE:
            cache.pop(next(iter(cache)))
        cache[key] = compute()
    return cache[key]


def demonstration(config: ExperimentConfig | None = None) -> pipeline.Demonstration:
    """The encoded demonstration for ``config`` (default settings if None)."""
    config = ExperimentConfig() if config is None else config

    def build():
        with threadpool_limits(1):  # the same numbers whatever BLAS's default thread count
            return pipeline.build_demonstration(
                robot_limits(DEFAULT.replace(n_modules=config.n_modules)),
                robot_length=config.robot_length,
                n_components=config.n_components,
                kp=config.dsgmr_kp,
                channel_std=config.channel_std,
                gmm_seed=config.gmm_seed,
                raw=config.demo_recording(),
            )

    return _cached(_DEMOS, _demo_key(config), build)


def reproduction_error(config: ExperimentConfig | None = None) -> dict:
    """``pipeline.reproduction_error`` of the demonstration (a copy; computed once)."""
    config = ExperimentConfig() if config is None else config

    def compute():
        with threadpool_limits(1):
            return pipeline.reproduction_error(demonstration(config))

    return dict(_cached(_REPRODUCTION, _demo_key(config), compute))


def goal_workspace(config: ExperimentConfig | None = None) -> dict:
    """How far each goal (t = 0.2, 0.5, 1) lies outside the robot's pressure-feasible static
    workspace (``goals.goals_to_workspace``; 0 = reached): {"distance_mm" (3,),
    "max_distance_mm", "outside" (3,) bools, "reached_below_mm"}.  Computed once per setting."""
    config = ExperimentConfig() if config is None else config

    def compute():
        from stiffflop_learning.experiment.goals import goals_to_workspace
        from stiffflop_sim.control.controller import controller_for
        from stiffflop_sim.model import generator as model
        from stiffflop_sim.model import resources
        from stiffflop_sim.probes import workspace

        # the per-module projection: the same feasible set, cheaper inside Nelder-Mead
        path = config.model_path or resources.SCENE_XML
        scene = model.load_model(path)
        with threadpool_limits(1):  # as everything else: no spinning BLAS threads
            row = goals_to_workspace(
                controller_for(scene, path, feasibility="module"), demonstration(config).points
            )
        mm = 1e3 * row["distance_m"]
        return {
            "distance_mm": mm.tolist(),
            "max_distance_mm": float(mm.max()),
            "outside": [bool(d >= workspace.REACHED) for d in row["distance_m"]],
            "reached_below_mm": 1e3 * workspace.REACHED,
        }

    key = _demo_key(config)
    out = _cached(_WORKSPACE, key, compute)
    return {k: (list(v) if isinstance(v, list) else v) for k, v in out.items()}

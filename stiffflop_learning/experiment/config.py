"""``ExperimentConfig``: every setting of the paper's experiment, in one frozen dataclass.

The config is written to the output folder (``config.json``) and compared on resume: a run
resumes only with the settings that produced its checkpoints.  ``iterations`` may grow on
resume, and the output options (video size, worker count, progress bars) are not settings of
the experiment, so neither is compared.

The defaults are the paper's where it gives them (3 Gaussians, the reward's form); the others
are modelling or tuning choices.  The paper's 20 initial policies became 30 (with 10 fewer
iterations, the same 100 rollouts): 19 random draws span only 19 of the policy's 36 dimensions,
which confines the first regression steps (docs/figure13.md); ``n_initial=20`` is the paper's
protocol, which ``scripts/figure13.py`` runs.  Each default's reason, the
figures measured for it and the commands that regenerate them: ``docs/constants.md``
(section "experiment config"; the tuning history: ``docs/experiment.md``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib

from stiffflop_learning import octopus, pipeline, rwr
from stiffflop_sim.choices import FEASIBILITY_MODES, INITIAL_STATES
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.model import resources

__all__ = ["EVALUATORS", "INITIAL_SHAPES", "METHODS", "ExperimentConfig"]

METHODS = ("rwr", "cma", "both")
EVALUATORS = ("physics", "kinematic")
# how the initial random policies are spread (experiment.search.initial): along the directions
# that move the goal, or the paper's isotropic draw
INITIAL_SHAPES = ("goal", "isotropic")
CONFIG_FILE = "config.json"
CONFIG_FORMAT = "stiffflop-experiment-config"
CONFIG_VERSION = 1
# fields that may differ on resume: a longer budget continues the same runs
RESUMABLE = ("iterations",)
ROBOT_LENGTH_PER_MODULE = 0.059  # m: 0.118 m over two modules (docs/constants.md)
RECORDING_SUFFIXES = (".npz", ".csv")  # stiffflop_learning.octopus.load_recording
# settings added after version 1 was written, and their value in a config.json without them:
# such a file was written by a search that had no trust region, per direction or at all, no
# goal ridge, and isotropic initial policies
WRITTEN_BEFORE = {
    "rwr_max_step": None,
    "rwr_direction_step": None,
    "rwr_goal_ridge": 0.0,
    "initial_shape": "isotropic",
}


@dataclasses.dataclass(frozen=True)
class ExperimentConfig:
    """The experiment's settings (where each default comes from: docs/constants.md)."""

    runs: int = 1
    iterations: int = 70  # 30 + 70: the budget of 100 rollouts that 20 + 80 was
    seed: int = 0
    method: str = "rwr"
    evaluator: str = "physics"
    n_initial: int = 30  # the paper's 20, and 10 more (module docstring; docs/experiment.md)
    initial_spread: float = 0.03
    initial_shape: str = "goal"  # the initial spread's directions (experiment.search.initial)
    sigma0: float = 0.005
    n_best: int = 30
    rwr_backtrack: float = rwr.DEFAULT_BACKTRACK
    rwr_recovery: float = rwr.DEFAULT_RECOVERY
    rwr_max_step: float | None = 4.0  # goal-step trust region, std of the kept goals; None: off
    rwr_direction_step: float | None = 2.0  # per principal direction of the kept goals, std
    rwr_goal_ridge: float = 1e-5  # m: std of the goal-block ridge (rwr_regression, "Goal block")
    demo: str = "octopus"  # a built-in motion or a recording file
    demo_sha256: str | None = None  # of the recording file; filled in when the config is made
    n_modules: int = resources.DEFAULT_MODULES
    robot_length: float | None = None  # m; None: ROBOT_LENGTH_PER_MODULE * n_modules
    n_components: int = pipeline.N_COMPONENTS
    dsgmr_kp: float = pipeline.KP
    channel_std: float = pipeline.CHANNEL_STD
    gmm_seed: int = pipeline.GMM_SEED
    delta: float = 100.0  # 1/m
    motion_duration: float = 2.0  # s
    initial: str = "static"  # where a rollout starts: at rest at its first target
    settle: float = 0.3  # s
    tail: float = 0.01  # s
    feasibility: str = "tip"
    model_path: str | None = None  # scene.xml; None: the shipped model
    timestep: float | None = None  # s; None: the model's

    def __post_init__(self):
        _check_int("n_modules", self.n_modules, 1)
        if not _finite(self.n_modules):  # an integer beyond any float (JSON holds them)
            raise UserInputError(f"n_modules={_short(self.n_modules)}; no arm is that long")
        if self.model_path is not None and not isinstance(self.model_path, str):
            raise UserInputError(f"model_path={_short(self.model_path)}; must be a path or None")
        if self.robot_length is None:
            object.__setattr__(self, "robot_length", ROBOT_LENGTH_PER_MODULE * self.n_modules)
        if self.model_path is None and self.n_modules != resources.DEFAULT_MODULES:
            # a K no model can have is refused as such, before its folder name is looked up
            resources.check_module_count(self.n_modules)
            # the evaluators load ``model_path or`` the two-module scene
            object.__setattr__(self, "model_path", str(resources.scene_xml(self.n_modules)))
        self._check_demo()
        for name, low in (("runs", 1), ("iterations", 0), ("seed", 0), ("n_initial", 2)):
            _check_int(name, getattr(self, name), low)
        _check_int("n_best", self.n_best, 1)
        _check_int("n_components", self.n_components, 1)
        _check_int("gmm_seed", self.gmm_seed, 0)
        _check_choice("method", self.method, METHODS)
        _check_choice("evaluator", self.evaluator, EVALUATORS)
        _check_choice("initial_shape", self.initial_shape, INITIAL_SHAPES)
        _check_choice("feasibility", self.feasibility, FEASIBILITY_MODES)
        _check_choice("initial", self.initial, INITIAL_STATES)
        for name in ("initial_spread", "sigma0", "robot_length", "delta", "motion_duration"):
            _check_positive(name, getattr(self, name))
        for name in ("dsgmr_kp", "channel_std"):
            _check_positive(name, getattr(self, name))
        for name in ("settle", "tail"):
            value = getattr(self, name)
            if not (_is_real(value) and _finite(value) and value >= 0):
                raise UserInputError(f"{name}={value!r} s; must be finite and >= 0")
        backtrack, recovery = self.rwr_backtrack, self.rwr_recovery
        if not (
            _is_real(backtrack)
            and _is_real(recovery)
            and _finite(recovery)
            and 0 < backtrack <= 1 <= recovery
        ):
            raise UserInputError(
                f"rwr_backtrack={self.rwr_backtrack!r}, rwr_recovery={self.rwr_recovery!r}; "
                "allowed: 0 < backtrack <= 1 <= recovery"
            )
        for name in ("rwr_max_step", "rwr_direction_step"):
            value = getattr(self, name)
            if value is not None and not (_is_real(value) and _finite(value) and value > 0):
                raise UserInputError(f"{name}={value!r}; must be None (off) or finite and > 0")
        ridge = self.rwr_goal_ridge
        if not (_is_real(ridge) and _finite(ridge) and ridge >= 0):
            raise UserInputError(f"rwr_goal_ridge={ridge!r} m; must be finite and >= 0")
        if self.timestep is not None:
            _check_positive("timestep", self.timestep)

    def _check_demo(self) -> None:
        """A built-in name, or a recording file that encodes: read it, check it, hash it."""
        if not isinstance(self.demo, str) or not self.demo:
            raise UserInputError(f"demo={self.demo!r}; must be a built-in motion or a file")
        if self.demo_sha256 is not None and not _is_sha256(self.demo_sha256):
            raise UserInputError(
                f"demo_sha256={self.demo_sha256!r}; must be 64 hexadecimal digits or None"
            )
        if self.demo in pipeline.BUILTIN_MOTIONS:
            if self.demo_sha256 is not None:
                raise UserInputError(f"demo_sha256 is for a recording file, not demo={self.demo!r}")
            return
        path = pathlib.Path(self.demo)
        if path.suffix not in RECORDING_SUFFIXES:
            raise UserInputError(
                f"demo={self.demo!r}; allowed: a built-in motion "
                f"({', '.join(pipeline.BUILTIN_MOTIONS)}) or a {'/'.join(RECORDING_SUFFIXES)} "
                "recording (stiffflop_learning.octopus.load_recording)"
            )
        digest, _ = demo_check(path, self.robot_length)
        object.__setattr__(self, "demo", str(path.resolve()))
        if self.demo_sha256 is None:  # a config read back from config.json keeps its hash
            object.__setattr__(self, "demo_sha256", digest)

    def demo_recording(self):
        """The raw recording (T, N, 3) m that ``demo`` names (``pipeline.BUILTIN_MOTIONS``, or
        the file, refused if its content is no longer the one ``demo_sha256`` records)."""
        if self.demo in pipeline.BUILTIN_MOTIONS:
            return pipeline.BUILTIN_MOTIONS[self.demo]()
        digest, raw = demo_check(pathlib.Path(self.demo), self.robot_length)
        if digest != self.demo_sha256:
            raise UserInputError(
                f"demo {self.demo} has changed since this config was made (sha256 "
                f"{self.demo_sha256[:12]}... then, {digest[:12]}... now)"
            )
        return raw

    @property
    def budget(self) -> int:
        """Rollouts per run: the initial batch and one per iteration."""
        return self.n_initial + self.iterations

    @property
    def methods(self) -> tuple[str, ...]:
        return ("rwr", "cma") if self.method == "both" else (self.method,)

    def replace(self, **changes) -> ExperimentConfig:
        """A copy with ``changes``; what was derived from a changed field is derived again
        (``robot_length`` and ``model_path`` from ``n_modules``, ``demo_sha256`` from
        ``demo``) unless it is given too."""
        if "n_modules" in changes:
            if self.robot_length == ROBOT_LENGTH_PER_MODULE * self.n_modules:
                changes.setdefault("robot_length", None)
            if self.n_modules != resources.DEFAULT_MODULES and self.model_path == str(
                resources.scene_xml(self.n_modules)
            ):
                changes.setdefault("model_path", None)
        if "demo" in changes:
            changes.setdefault("demo_sha256", None)
        return dataclasses.replace(self, **changes)

    # ---- the file in the output folder ---------------------------------------------------
    def to_json(self) -> dict:
        return {"format": CONFIG_FORMAT, "version": CONFIG_VERSION, **dataclasses.asdict(self)}

    @classmethod
    def from_json(cls, blob: dict, source: str = "config") -> ExperimentConfig:
        check_format(blob, CONFIG_FORMAT, CONFIG_VERSION, source)
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(blob) - names - {"format", "version"})
        if unknown:
            raise UserInputError(f"{source} has unknown settings {unknown}")
        settings = {k: v for k, v in blob.items() if k in names}
        for name, then in WRITTEN_BEFORE.items():  # what a setting that a file lacks was then
            settings.setdefault(name, then)
        return cls(**settings)

    def write(self, out_dir: pathlib.Path) -> None:
        from stiffflop_sim.atomic import atomic_write_json

        atomic_write_json(pathlib.Path(out_dir) / CONFIG_FILE, self.to_json())

    def settled_for(self, stored: ExperimentConfig) -> ExperimentConfig:
        """This config, with each setting newer than version 1 (``WRITTEN_BEFORE``) taken from
        ``stored`` where this one keeps the default and ``stored`` has the value such a file
        meant: a folder written before the setting existed (the command line cannot set it)
        resumes as it ran."""
        defaults = {field.name: field.default for field in dataclasses.fields(self)}
        changes = {
            name: then
            for name, then in WRITTEN_BEFORE.items()
            if getattr(stored, name) == then and getattr(self, name) == defaults[name]
        }
        return self.replace(**changes) if changes else self

    def check_resume(self, stored: ExperimentConfig) -> None:
        """Refuse to continue checkpoints written under other settings (one line per cause)."""
        for field in dataclasses.fields(self):
            if field.name in RESUMABLE:
                continue
            mine, theirs = getattr(self, field.name), getattr(stored, field.name)
            if field.name == "demo_sha256" and mine != theirs and self.demo == stored.demo:
                raise UserInputError(
                    f"resume: the recording {self.demo} has changed since the checkpoints were "
                    f"written (sha256 {theirs[:12]}... then, {mine[:12]}... now); restore it or "
                    "start a new output folder"
                )
            if mine != theirs:
                raise UserInputError(
                    f"resume: {field.name}={mine!r} differs from the checkpoints' "
                    f"{field.name}={theirs!r}; resume with the settings in {CONFIG_FILE} "
                    "(only --iterations and --workers may change)"
                )


def demo_check(path: pathlib.Path, robot_length: float):
    """(SHA-256 of the file's bytes, its recording (T, N, 3) m), after checking that the
    recording encodes (``pipeline.scale_recording``); anything wrong is one UserInputError."""
    import hashlib

    try:
        content = path.read_bytes()
    except OSError as error:
        raise UserInputError(f"demo {path}: cannot read the recording ({error})") from error
    try:
        raw = octopus.load_recording(path)
        pipeline.scale_recording(raw, robot_length)
    except (FileNotFoundError, ValueError) as error:
        text = str(error)
        raise UserInputError(
            text if text.startswith(str(path)) else f"demo {path}: {text}"
        ) from error
    return hashlib.sha256(content).hexdigest(), raw


def read_config(out_dir: pathlib.Path) -> ExperimentConfig | None:
    """The config stored in ``out_dir``, or None if there is none.  A file that is not such a
    config (unreadable, not UTF-8 JSON, another format or version, a setting of the wrong type
    or outside what is allowed) is one UserInputError line naming the file."""
    path = pathlib.Path(out_dir) / CONFIG_FILE
    if not path.is_file():
        return None
    try:
        return ExperimentConfig.from_json(read_json(path), str(path))
    except UserInputError as error:
        if str(path) in str(error):
            raise
        raise UserInputError(f"{path}: {error}") from error


def read_json(path: pathlib.Path):
    """The JSON in ``path``; an unreadable file is the user's (one line), not a bug."""
    try:
        return json.loads(pathlib.Path(path).read_bytes().decode("utf-8"))
    except (OSError, ValueError) as error:  # JSONDecodeError, UnicodeDecodeError: ValueErrors
        text = " ".join(str(error).split())
        raise UserInputError(f"{path} is not readable JSON ({text})") from error


def check_format(blob, name: str, version: int, source: str) -> None:
    """Refuse a file of another format, or of another version of this one."""
    if not isinstance(blob, dict) or blob.get("format") != name:
        raise UserInputError(f"{source} is not a {name!r} file")
    stored = blob.get("version")
    if isinstance(stored, bool) or not isinstance(stored, int) or stored != version:
        raise UserInputError(
            f"{source} has format version {_short(stored)}; this version reads "
            f"{version}: start a new output folder"
        )


def _short(value, limit: int = 80) -> str:
    """``repr(value)`` cut to ``limit`` characters, for a message."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _is_real(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _finite(value) -> bool:
    """math.isfinite that says False for an integer too large for a float (JSON has them)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _is_sha256(value) -> bool:
    return (
        isinstance(value, str) and len(value) == 64 and all(c in "0123456789abcdef" for c in value)
    )


def _check_int(name: str, value, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise UserInputError(f"{name}={value!r}; must be an integer >= {low}")


def _check_positive(name: str, value) -> None:
    if not (_is_real(value) and _finite(value) and value > 0):
        raise UserInputError(f"{name}={value!r}; must be finite and > 0")


def _check_choice(name: str, value, allowed) -> None:
    if value not in allowed:
        raise UserInputError(f"{name}={value!r}; allowed: {', '.join(map(repr, allowed))}")

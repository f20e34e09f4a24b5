"""The record of a run (``run.npz``, ``summary.json``) and its plain-MuJoCo replay.

Per physics step the record holds the time, the ctrl applied during that step and the state
before it; tip, tip target and measured module states are derived after the run
(``derive_record``) from the frames of the sites they need, which the loop copies from each
step's own forward pass (the kinematics of the state before the step: what ``mj_kinematics``
of the recorded qpos gives, bit for bit), so the loop stays close to bare ``mj_step`` speed.
A search needs far less: ``ControlTrace`` is the measured tip at the control instants alone.
The loops that step a run and collect these are in ``stepping``.  The
ctrl holds every input: chamber valve commands, jamming inputs and the external tip load, so
replaying it from ``qpos0``, ``qvel0`` and ``act0`` (the chamber pressures, the lag's state) in
plain MuJoCo on the same model file reproduces ``tip`` exactly (``replay_tips``; tested).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import pathlib

import mujoco
import numpy as np

from stiffflop_sim.atomic import atomic_write_npz, atomic_write_text
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.kinematics import cc as kinematics
from stiffflop_sim.model.resources import model_dir, shipped_module_counts
from stiffflop_sim.model.scenes import SCENES
from stiffflop_sim.physics.layout import ArmLayout

__all__ = [
    "BAD_STATE",
    "ControlTrace",
    "RecordedSteps",
    "RunRecord",
    "derive_record",
    "file_sha256",
    "record_sites",
    "replay_tips",
    "tips_in_base",
    "unstable",
]


@dataclasses.dataclass
class RunRecord:
    time: np.ndarray  # (N,) s, simulation time at the start of each step
    ctrl: np.ndarray  # (N, nu) control applied during each step (chambers in Pa)
    qpos: np.ndarray  # (N, nq) state at the start of each step
    qpos0: np.ndarray  # (nq,)
    qvel0: np.ndarray  # (nv,)
    act0: np.ndarray  # (na,) chamber pressures (Pa) at the start: the lag's state
    tip: np.ndarray  # (N, 3) m, measured tip, base frame
    tip_target: np.ndarray  # (N, 3) m, target tip by CC kinematics
    cc_measured: np.ndarray  # (N, K, 3) measured [L, alpha, beta]
    cc_target: np.ndarray  # (N, K, 3) feasible target [L, alpha, beta]
    stiffness: np.ndarray  # (N, K) jamming input v in [0, 1]
    tip_force: np.ndarray  # (N, 3) N, external load at the tip, base frame (zero if none)
    contact_force: np.ndarray  # (N, 3) N, net force the tissue exerts on the arm, base frame
    summary: dict

    def save(self, run_dir: str | pathlib.Path) -> None:
        """Write run.npz and summary.json atomically into ``run_dir``."""
        run_dir = pathlib.Path(run_dir)
        run_dir.mkdir(parents=True, exist_ok=True)
        arrays = {
            f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "summary"
        }
        atomic_write_npz(run_dir / "run.npz", **arrays)
        atomic_write_text(run_dir / "summary.json", json.dumps(self.summary, indent=2) + "\n")


@dataclasses.dataclass
class ControlTrace:
    """A run seen at its control instants only (``simulate.trace``): the measured tip there,
    and the summary, without the per-step record."""

    time: np.ndarray  # (M,) s, simulation time at each control instant
    tip: np.ndarray  # (M, 3) m, measured tip, base frame, then
    summary: dict


def record_sites(layout: ArmLayout) -> np.ndarray:
    """The sites whose frames the record derives from: base, module bases, module tips."""
    return np.concatenate([[layout.base_site], layout.module_base_sites, layout.module_tip_sites])


def tips_in_base(xpos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
    """The robot tip (N, 3) in the base frame from frames (N, S, 3), (N, S, 9) of
    ``record_sites``; the one formula for the record and the control trace."""
    base_rot = xmat[:, 0].reshape(-1, 3, 3)
    return np.einsum("nji,nj->ni", base_rot, xpos[:, -1] - xpos[:, 0])


def site_frames(model, layout: ArmLayout, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Frames (N, S, 3), (N, S, 9) of ``record_sites`` at each row of ``qpos`` (N, nq), by
    ``mj_kinematics`` (for an integrator whose steps do not leave the pre-step kinematics in
    data: RK4)."""
    data = mujoco.MjData(model)
    sites = record_sites(layout)
    n = qpos.shape[0]
    xpos, xmat = np.empty((n, sites.size, 3)), np.empty((n, sites.size, 9))
    for k in range(n):
        data.qpos[:] = qpos[k]
        mujoco.mj_kinematics(model, data)
        xpos[k], xmat[k] = data.site_xpos[sites], data.site_xmat[sites]
    return xpos, xmat


def file_sha256(path: str | pathlib.Path) -> str:
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


def model_names(model_file) -> dict:
    """How a record names its model so that it is found from any folder (``locate_model``):
    the scene file's absolute path and the sha256 of its bytes and of the robot file beside it
    (``stiffflop.xml``, which the scene includes); all None without a file."""
    if not model_file:
        return {"model_file": None, "model_sha256": None, "robot_file_sha256": None}
    path = pathlib.Path(model_file).resolve()
    scene_sha, robot_sha = _digests_of(path)
    return {"model_file": str(path), "model_sha256": scene_sha, "robot_file_sha256": robot_sha}


def locate_model(names: dict, what: str, beside: pathlib.Path | None = None) -> pathlib.Path:
    """The scene file that ``names`` (``model_names``' keys) names: its path when the file
    there still has the recorded bytes (a relative path of an older record is tried
    ``beside`` the record too); else the shipped scene with those bytes, wherever this package
    is installed; else a ``UserInputError`` that starts with ``what``."""
    named = names.get("model_file")
    digests = None
    if names.get("model_sha256"):
        digests = (names["model_sha256"], names.get("robot_file_sha256"))
    if named:
        path = pathlib.Path(named)
        if not path.is_absolute() and beside is not None and (beside / path).is_file():
            path = beside / path
        if path.is_file() and (digests is None or _digests_of(path) == digests):
            return path
    if digests is not None:
        for shipped in _shipped_scenes():
            if _digests_of(shipped) == digests:
                return shipped
    state = "has changed since" if named and pathlib.Path(named).is_file() else "does not exist"
    raise UserInputError(
        f"{what}, {named or 'unnamed'}, {state}, and no shipped model has its bytes; pass "
        "--model with the scene file it was made with"
    )


def _digests_of(path: pathlib.Path) -> tuple:
    robot = path.with_name("stiffflop.xml")
    return file_sha256(path), file_sha256(robot) if robot.is_file() else None


def _shipped_scenes() -> list[pathlib.Path]:
    files = [scene.file for scene in SCENES.values()]
    return [model_dir(k) / name for k in shipped_module_counts() for name in files]


@dataclasses.dataclass(frozen=True, kw_only=True)
class RecordedSteps:
    """What the recorded loop (``stepping.step_recorded``) kept of a run's N physics steps, from
    which ``derive_record`` derives the ``RunRecord``."""

    time: np.ndarray  # (N,) s, simulation time at the start of each step
    ctrl: np.ndarray  # (N, nu) control applied during each step (chambers in Pa)
    qpos: np.ndarray  # (N, nq) state at the start of each step
    qpos0: np.ndarray  # (nq,) the state the record starts from
    qvel0: np.ndarray  # (nv,)
    act0: np.ndarray  # (na,) chamber pressures (Pa): the lag's state
    contact_force: np.ndarray  # (N, 3) N, net force the tissue exerts on the arm, base frame
    # frames of ``record_sites`` before each step: xpos (N, S, 3), xmat (N, S, 9); None:
    # computed from qpos (``site_frames``; RK4, whose steps do not leave them in data)
    frames: tuple[np.ndarray, np.ndarray] | None = None


def derive_record(
    model: mujoco.MjModel, layout: ArmLayout, steps: RecordedSteps, reference, summary: dict
) -> RunRecord:
    """The ``RunRecord`` of the recorded ``steps``: tips, targets and module states from the
    frames of ``record_sites`` before each step; the targets and the jamming input from
    ``reference`` (``control.reference.Reference``: what the controller was given) at the
    steps' times from the first.  ``summary``: the run's summary fields, after the tip error
    and ``n_steps`` that are derived here."""
    time, ctrl, qpos = steps.time, steps.ctrl, steps.qpos
    n = qpos.shape[0]
    xpos, xmat = site_frames(model, layout, qpos) if steps.frames is None else steps.frames
    sites = record_sites(layout)
    k_mod = layout.n_modules
    rot = xmat.reshape(n, sites.size, 3, 3)
    tips = tips_in_base(xpos, xmat)
    r_rel = np.swapaxes(rot[:, 1 : 1 + k_mod], -1, -2) @ rot[:, 1 + k_mod :]
    lengths = layout.rest_length + qpos[:, layout.slide_qpos].sum(axis=-1)
    cc_meas = kinematics.cc_from_rotation(r_rel, lengths)
    elapsed = time - time[0] if n else time
    cc_target = kinematics.cc_from_bending_vector(reference.bending_at(elapsed))
    tip_target, _ = kinematics.tip_pose(cc_target)
    err_mm = 1e3 * np.linalg.norm(tips - tip_target, axis=-1)
    tip_force = ctrl[:, layout.tip_force_ctrl] if layout.tip_force_ctrl is not None else None
    fields = {
        "tip_error_mm": {
            "rms": float(np.sqrt(np.mean(err_mm**2))) if n else None,
            "max": float(err_mm.max()) if n else None,
            "final": float(err_mm[-1]) if n else None,
        },
        "n_steps": int(n),
        **summary,
    }
    return RunRecord(
        time=time,
        ctrl=ctrl,
        qpos=qpos,
        qpos0=steps.qpos0,
        qvel0=steps.qvel0,
        act0=steps.act0,
        tip=tips,
        tip_target=tip_target,
        cc_measured=cc_meas,
        cc_target=cc_target,
        stiffness=reference.stiffness_at(elapsed),
        tip_force=np.zeros((n, 3)) if tip_force is None else tip_force,
        contact_force=steps.contact_force,
        summary=fields,
    )


def replay_tips(model: mujoco.MjModel, qpos0, qvel0, ctrl, act0=None) -> np.ndarray:
    """Plain-MuJoCo replay: tip (N, 3) in the base frame before each step."""
    layout = ArmLayout(model)
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = qpos0, qvel0
    if act0 is not None:
        data.act[:] = act0
    # mocap and other state stay at their defaults, as at the start of the run
    tips = np.empty((len(ctrl), 3))
    for k, u in enumerate(ctrl):
        mujoco.mj_kinematics(model, data)
        tips[k] = layout.tip_position(data)
        data.ctrl[:] = u
        mujoco.mj_step(model, data)
    return tips


# the warnings of a non-finite state (MuJoCo resets the data after them)
BAD_STATE = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
)


def bad_state_flags(data: mujoco.MjData) -> list:
    """MuJoCo's warning counters for a non-finite state (live views into ``data``)."""
    return [data.warning[w] for w in BAD_STATE]


def unstable(data: mujoco.MjData, layout: ArmLayout, flags: list | None = None, qpos=None) -> bool:
    """MuJoCo flagged (and reset) a non-finite state, or the chain diverged; ``flags``:
    ``bad_state_flags(data)``, and ``qpos``: ``data.qpos``, fetched once for a loop."""
    flags = bad_state_flags(data) if flags is None else flags
    if flags[0].number or flags[1].number or flags[2].number:
        return True
    # a joint bent past pi (or a slide of more than pi metres, NaN included) has diverged;
    # |qpos|^2 <= 9 < pi^2 bounds every entry (one product, not two reductions)
    qpos = data.qpos if qpos is None else qpos
    if qpos.dot(qpos) <= 9.0:  # (qpos @ qpos: the same, slower for 1-D arrays)
        return False
    return not (qpos.max() <= np.pi and qpos.min() >= -np.pi)

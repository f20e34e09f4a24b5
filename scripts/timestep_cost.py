"""The cost part of ``timestep_study.py``: what a bare ``mj_step`` of the default model spends,
and which model options make it cheaper without changing the physics.

- ``data.timer`` per stage (mjTIMER_*) over ``TIMER_STEPS`` steps under constant chamber
  pressures (the least loaded of ``ROUNDS`` runs), in us per step and as a share of
  mjTIMER_STEP;
- the pipeline functions of the position stage called one by one (best of ``ROUNDS``
  interleaved rounds), beside ``mj_step``;
- whether the default scene can make a contact or any other constraint at all (geom pairs
  whose contype/conaffinity bits match, explicit pairs, equality constraints, joint and tendon
  limits, friction loss, flexes): if not, disabling contact and constraint is exact;
- option variants and two model changes, each timed side by side with the default (median over
  ``ROUNDS`` of the ratio of back-to-back CPU times) and checked
  by replaying the recorded ctrl of the default's imitation and sweep rollouts from their
  recorded start: max |tip - tip_default| (m).  An option "does not change the physics" when
  that is 0 (bit-identical) or below ``SAME_TIP`` m.
"""

from __future__ import annotations

import copy
import math
import time

import mujoco
import numpy as np

from stiffflop_sim.model import generator as model
from stiffflop_sim.model import scenes
from stiffflop_sim.params import DEFAULT

__all__ = ["cost_study", "cost_tables"]

TIMER_STEPS = 2000
ROUNDS = 5
STEPS = 1500  # mj_step calls per timing round of a variant
CALLS = 2000  # calls per timing round of one pipeline function
SAME_TIP = 1e-9  # m: below this the tip paths are the same (round-off, 1 nm)
_D = mujoco.mjtDisableBit
POSITION_FUNCTIONS = (
    "mj_kinematics",
    "mj_comPos",
    "mj_tendon",
    "mj_transmission",
    "mj_crb",
    "mj_factorM",
    "mj_collision",
    "mj_fwdVelocity",
    "mj_fwdActuation",
    "mj_fwdAcceleration",
)


def _flags(*bits):
    def apply(m):
        for bit in bits:
            m.opt.disableflags |= bit
        return m

    return apply


def _option(name, value):
    def apply(m):
        setattr(m.opt, name, value)
        return m

    return apply


def _no_jamming(_m):
    spec = model.build_robot_spec(DEFAULT)
    for actuator in list(spec.actuators):
        if actuator.name.endswith(("_jam", "_jamhold")):
            spec.delete(actuator)
    spec.compile()
    assets = {"stiffflop.xml": spec.to_xml().encode()}
    return mujoco.MjModel.from_xml_string(scenes.scene_text("default"), assets)


VARIANTS = {  # name: (kind, build from a copy of the default model)
    "jacobian dense": ("option", _option("jacobian", mujoco.mjtJacobian.mjJAC_DENSE)),
    "jacobian sparse": ("option", _option("jacobian", mujoco.mjtJacobian.mjJAC_SPARSE)),
    "contact off": ("option", _flags(_D.mjDSBL_CONTACT)),
    "constraint off": ("option", _flags(_D.mjDSBL_CONSTRAINT)),
    "contact + constraint off": ("option", _flags(_D.mjDSBL_CONTACT, _D.mjDSBL_CONSTRAINT)),
    "sensor off": ("option (sensordata not computed)", _flags(_D.mjDSBL_SENSOR)),
    "euler": (
        "integrator (exact unjammed only)",
        _option("integrator", mujoco.mjtIntegrator.mjINT_EULER),
    ),
    "no jamming actuators": ("model change", _no_jamming),
}


def timer_breakdown(m: mujoco.MjModel, ctrl: np.ndarray) -> dict:
    """``data.timer`` per stage over TIMER_STEPS steps: of ROUNDS runs, the one with the least
    mjTIMER_STEP time (the timers are wall clock, so a run the machine interrupted reads high)."""
    d = mujoco.MjData(m)
    d.ctrl[:] = ctrl
    mujoco.mj_step(m, d, nstep=300)
    best = None
    for _ in range(ROUNDS):
        for timer in d.timer:
            timer.duration, timer.number = 0.0, 0
        mujoco.mj_step(m, d, nstep=TIMER_STEPS)
        total = d.timer[mujoco.mjtTimer.mjTIMER_STEP].duration
        if best is None or total < best[0]:
            best = (total, [(t.duration, t.number) for t in d.timer])
    total, timers = best
    stages = {
        mujoco.mjtTimer(i).name.removeprefix("mjTIMER_"): {
            "us_per_step": 1e6 * duration / TIMER_STEPS,
            "share": duration / total,
        }
        for i, (duration, number) in enumerate(timers)
        if number
    }
    return {"steps_per_s": TIMER_STEPS / total, "nefc": int(d.nefc), "stages": stages}


def function_costs(m: mujoco.MjModel, ctrl: np.ndarray) -> dict:
    """us per call of each pipeline function (Python call overhead subtracted)."""
    d = mujoco.MjData(m)
    d.ctrl[:] = ctrl
    mujoco.mj_step(m, d, nstep=300)
    mujoco.mj_forward(m, d)
    state = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    calls = {name: getattr(mujoco, name) for name in POSITION_FUNCTIONS}
    calls.update(mj_step=mujoco.mj_step, noop=lambda m, d: None)
    best = dict.fromkeys(calls, math.inf)
    for _ in range(ROUNDS):
        for name, call in calls.items():
            mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
            mujoco.mj_forward(m, d)
            start = time.process_time()
            for _ in range(CALLS):
                call(m, d)
            best[name] = min(best[name], (time.process_time() - start) / CALLS)
    noop = best.pop("noop")
    return {name: 1e6 * (value - noop) for name, value in best.items()}


def possible_constraints(m: mujoco.MjModel) -> dict:
    """Everything that could ever make a constraint row in this model (0: none can)."""
    bodies = m.geom_bodyid
    contype, conaffinity = m.geom_contype, m.geom_conaffinity
    pairs = 0
    for i in range(m.ngeom):
        for j in range(i + 1, m.ngeom):
            compatible = (contype[i] & conaffinity[j]) or (contype[j] & conaffinity[i])
            pairs += bool(compatible and m.body_weldid[bodies[i]] != m.body_weldid[bodies[j]])
    return {
        "collidable_geom_pairs": int(pairs),
        "explicit_pairs": int(m.npair),
        "equality": int(m.neq),
        "joint_limits": int(m.jnt_limited.sum()),
        "tendon_limits": int(m.tendon_limited.sum()),
        "dof_frictionloss": int((m.dof_frictionloss > 0).sum()),
        "tendon_frictionloss": int((m.tendon_frictionloss > 0).sum()),
        "flexes": int(m.nflex),
    }


def _ctrl_columns(variant: mujoco.MjModel, base: mujoco.MjModel) -> np.ndarray:
    names = [mujoco.mj_id2name(base, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(base.nu)]
    kept = [mujoco.mj_id2name(variant, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(variant.nu)]
    return np.array([names.index(name) for name in kept])


def _burst(m: mujoco.MjModel, d: mujoco.MjData) -> float:
    """CPU seconds of this process (robust to other jobs) for STEPS mj_step calls."""
    start = time.process_time()
    mujoco.mj_step(m, d, nstep=STEPS)
    return time.process_time() - start


def variants(m: mujoco.MjModel, records: dict, replay_tips, ctrl: np.ndarray) -> dict:
    built = {"default": m}
    built.update({name: build(copy.deepcopy(m)) for name, (_, build) in VARIANTS.items()})
    datas = {}
    for name, variant in built.items():
        d = mujoco.MjData(variant)
        d.ctrl[:] = ctrl[_ctrl_columns(variant, m)]
        mujoco.mj_step(variant, d, nstep=300)
        datas[name] = d
    ratios = {name: [] for name in built}
    for _ in range(ROUNDS):
        for name, variant in built.items():  # the default, then the variant, back to back
            base = _burst(m, datas["default"])
            ratios[name].append(base / _burst(variant, datas[name]))
    base = {
        run: replay_tips(m, record.qpos0, record.qvel0, record.ctrl, record.act0)
        for run, record in records.items()
    }
    out = {}
    for name, variant in built.items():
        columns = _ctrl_columns(variant, m)
        deviation = {}
        for run, record in records.items():
            ctrl_run = record.ctrl[:, columns]
            tips = replay_tips(variant, record.qpos0, record.qvel0, ctrl_run, record.act0)
            deviation[run] = float(np.abs(tips - base[run]).max())
        out[name] = {
            "kind": VARIANTS[name][0] if name in VARIANTS else "",
            "speedup": float(np.median(ratios[name])),
            "max_tip_change_m": deviation,
            "same_physics": all(v <= SAME_TIP for v in deviation.values()),
        }
    return out


def cost_study(m: mujoco.MjModel, records: dict, replay_tips) -> dict:
    """The cost part (module docstring); ``records``: the default's imitation and sweep runs."""
    ctrl = records["imitation"].ctrl[len(records["imitation"].ctrl) // 2]  # a mid-run command
    return {
        "model": {"nv": m.nv, "nu": m.nu, "ntendon": m.ntendon, "nwrap": m.nwrap},
        "timers": timer_breakdown(m, ctrl),
        "functions_us": function_costs(m, ctrl),
        "possible_constraints": possible_constraints(m),
        "variants": variants(m, records, replay_tips, ctrl),
    }


def cost_tables(cost: dict) -> str:
    timers = cost["timers"]
    lines = [
        f"bare mj_step (data.timer, wall clock): {timers['steps_per_s']:.0f} steps/s, "
        f"nefc = {timers['nefc']}",
        "",
        "| stage (mjTIMER_) | us per step | share of STEP |",
        "| --- | --- | --- |",
    ]
    for name, stage in timers["stages"].items():
        lines.append(f"| {name} | {stage['us_per_step']:.2f} | {100 * stage['share']:.1f} % |")
    lines += ["", "| function (CPU time, one by one) | us per call |", "| --- | --- |"]
    lines += [f"| {name} | {us:.2f} |" for name, us in cost["functions_us"].items()]
    possible = ", ".join(f"{k} {v}" for k, v in cost["possible_constraints"].items())
    lines += ["", f"possible constraints in the default scene: {possible}", ""]
    lines += [
        "| variant | kind | speed-up (x default) | max tip change, imitation / sweep (m) |"
        " same physics |",
        "| --- | --- | --- | --- | --- |",
    ]
    for name, row in cost["variants"].items():
        change = row["max_tip_change_m"]
        lines.append(
            f"| {name} | {row['kind']} | {row['speedup']:.3f} | {change['imitation']:.1e} / "
            f"{change['sweep']:.1e} | {'yes' if row['same_physics'] else 'no'} |"
        )
    return "\n".join(lines) + "\n"

"""Time step, integrator and link count: tip error against a fine reference, cost, options.

Parts (``--part``, default both):

- ``cost``: the bare ``mj_step`` of the committed default model.  ``data.timer`` per stage
  (mjTIMER_*) under constant chamber pressures, and the model options that could make it
  cheaper, each timed side by side with the default (best of ``ROUNDS`` interleaved rounds)
  and checked on the physics: the recorded ctrl of the default's imitation and sweep
  rollouts replayed from their recorded start (``record.replay_tips``), max |tip - tip_default|.
- ``grid``: for each (integrator, dt, links per module) the model is generated and its chamber
  map identified in memory (``model.build_model``, ``identify_module.identify``; nothing written to
  ``models/``), then (i) stability from ``home``, 1 s under every chamber at p_max, one chamber
  at p_max, and every module jammed at k_max; (ii) the octopus-imitation rollout, the
  demonstration's own policy run as the experiment's physics evaluator runs it
  (``ExperimentConfig()`` defaults: settle, initial state, duration, reward); (iii) the sweep
  demo as the tip-error regression runs it (``tip_errors.dynamic_sweep``).  Tip paths on a
  common 10 ms grid, errors against the 0.25 ms, 12-link implicitfast reference and against
  the current default; throughput as bare ``mj_step`` steps/s and simulated seconds per wall
  second, ratios to the default timed in the same process.

The Kelvin-Voigt damping study (tau at 1 ms) is ``scripts/damping_study.py``.

Usage: ``nice -n 10 python scripts/timestep_study.py [--out DIR] [--part cost grid]``.
Writes ``timestep_study.json``, ``timestep_paths.npz`` (tip paths, the resume cache) and
``timestep_study.md`` (the tables) into ``--out`` (default ``results/studies/``).  A rerun
reuses every grid row already in ``--out`` (same MuJoCo version and settings); ``--force``
recomputes them.  Every run is deterministic; only the timings vary.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from stiffflop_learning import pipeline
from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.rollouts.evaluators import experiment_run
from stiffflop_learning.rwr_regression import reward_from_distances
from stiffflop_sim.atomic import atomic_write_json, atomic_write_npz, atomic_write_text
from stiffflop_sim.control.controller import CCController
from stiffflop_sim.errors import SimulationUnstableError
from stiffflop_sim.model import generator as model
from stiffflop_sim.params import DEFAULT
from stiffflop_sim.physics import identify as identify_module
from stiffflop_sim.physics.layout import ArmLayout
from stiffflop_sim.probes import tip_errors as regression
from stiffflop_sim.run.record import replay_tips

sys.path.insert(0, str(Path(__file__).resolve().parent))
import timestep_cost  # noqa: E402  (the cost part)

REFERENCE = ("implicitfast", 0.25, 12)
DEFAULT_ROW = (DEFAULT.sim.integrator, 1e3 * DEFAULT.sim.timestep, DEFAULT.sim.segments_per_module)
# 1.25, 5/3 and 2.5 ms divide the 5 ms control period (4, 3, 2 steps); at 2 and 4 ms the
# controller runs every 4 ms (``CCController.steps_per_control`` rounds 2.5 and 1.25 down)
TIMESTEPS_MS = (0.5, 1.0, 1.25, 5.0 / 3.0, 2.0, 2.5, 4.0)
LINKS = (8, 10, 12)
GRID = (
    [REFERENCE, DEFAULT_ROW]
    + [("implicitfast", dt, n) for n in LINKS for dt in TIMESTEPS_MS]
    + [("euler", dt, n) for n in LINKS for dt in TIMESTEPS_MS]
    + [("implicit", dt, 12) for dt in (1.0, 2.5)]
    + [("rk4", dt, 12) for dt in (0.5, 1.0)]
)
PATH_DT = 0.01  # s, the common grid of the tip paths
STABILITY_S = 1.0  # s per stability case
ROUNDS = 5  # timing rounds, each the default and the row back to back
RATE_STEPS = 1000  # mj_step calls per timing round
SETTINGS = {
    "reference": REFERENCE,
    "path_dt": PATH_DT,
    "stability_s": STABILITY_S,
    "mujoco": mujoco.__version__,
}
# the decision rule of issue 10: a cheaper default only where the tip changes by less than
TIP_TOLERANCE_MM = 0.1  # (imitation and sweep; the 30-run final reward by < 0.005 is run apart)


def key(row: tuple) -> str:
    integrator, dt_ms, links = row
    return f"{integrator}/{dt_ms:g}ms/{links}"


def build(row: tuple) -> mujoco.MjModel:
    integrator, dt_ms, links = row
    params = DEFAULT.replace(
        sim__integrator=integrator, sim__timestep=dt_ms * 1e-3, sim__segments_per_module=links
    )
    return model.build_model(params)


def stability(m: mujoco.MjModel) -> dict:
    """1 s from home per case; stable: no MuJoCo warning, finite state, time never reset."""
    layout = ArmLayout(m)
    p_max = layout.max_pressure
    one = np.zeros_like(p_max)
    one[0, 0] = p_max[0, 0]
    jammed = np.zeros(m.nu)
    jammed[layout.chamber_ctrl] = layout.ctrl_from_pressures(0.5 * p_max)[layout.chamber_ctrl]
    jammed[layout.jam_gain.ravel()] = layout.max_stiffness_ratio - 1.0
    cases = {
        "all_chambers": layout.ctrl_from_pressures(p_max),
        "one_chamber": layout.ctrl_from_pressures(one),
        "jammed": jammed,
    }
    out = {}
    home = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
    for name, ctrl in cases.items():
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, home)
        d.ctrl[:] = ctrl
        n = round(STABILITY_S / m.opt.timestep)
        mujoco.mj_step(m, d, nstep=n)
        ok = bool(
            np.isfinite(d.qpos).all()
            and abs(d.time - n * m.opt.timestep) < 1e-9
            and not any(d.warning[w].number for w in range(mujoco.mjtWarning.mjNWARNING))
        )
        out[name] = ok
    return out


def on_grid(record, duration: float) -> np.ndarray:
    grid = PATH_DT * np.arange(int(round(duration / PATH_DT)))
    return np.stack([np.interp(grid, record.time, record.tip[:, i]) for i in range(3)], -1)


def imitation(m: mujoco.MjModel, ctl: CCController) -> tuple[object, dict]:
    """The demonstration's policy, run as the experiment runs it (``evaluators.experiment_run``,
    on this arm) and scored as ``_score``."""
    config = ExperimentConfig()
    demo = task.demonstration(config)
    t = demo.t
    cc = demo.decoder.cc(demo.policy)
    start = time.perf_counter()
    record = experiment_run((m, ctl, None), config, cc, t)
    wall = time.perf_counter() - start
    times = config.motion_duration * t
    tips = np.stack([np.interp(times, record.time, record.tip[:, i]) for i in range(3)], -1)
    goal = pipeline.goal_from_tip_path(tips, t)
    distances = pipeline.goal_distances(goal, demo.goal)
    return record, {
        "reward": float(reward_from_distances(distances, config.delta)),
        "goal_distance_mm": (1e3 * distances).tolist(),
        "tracking_rms_mm": record.summary["tip_error_mm"]["rms"],
        "wall_s": wall,
        "path": on_grid(record, config.motion_duration + config.tail),
    }


def sweep(m: mujoco.MjModel, ctl: CCController) -> tuple[object, dict]:
    start = time.perf_counter()
    record = regression.dynamic_sweep(m, controller=ctl)
    wall = time.perf_counter() - start
    return record, {
        "tracking_rms_mm": record.summary["tip_error_mm"]["rms"],
        "tracking_max_mm": record.summary["tip_error_mm"]["max"],
        "n_clipped": record.summary["n_clipped_targets"],
        "wall_s": wall,
        "path": on_grid(record, record.summary["duration_s"]),
    }


def _stepping(m: mujoco.MjModel) -> mujoco.MjData:
    d = mujoco.MjData(m)
    layout = ArmLayout(m)
    d.ctrl[layout.chamber_ctrl] = (0.6 * layout.max_pressure * [1.0, 0.5, 0.0]).ravel()
    mujoco.mj_step(m, d, nstep=200)
    return d


def _burst(m: mujoco.MjModel, d: mujoco.MjData) -> float:
    """CPU seconds (this process only: robust to the other jobs) of RATE_STEPS mj_step calls."""
    start = time.process_time()
    mujoco.mj_step(m, d, nstep=RATE_STEPS)
    return time.process_time() - start


def throughput(rows: dict) -> None:
    """Bare mj_step steps/s of every row's model over the default's, in place.

    Each round times the default and then the row, back to back; the ratio is the median over
    ROUNDS such pairs, so a slow spell of the machine hits both sides of a pair alike.
    """
    default_model = build(DEFAULT_ROW)
    default_data = _stepping(default_model)
    for row in rows.values():
        m = build((row["integrator"], row["timestep_ms"], row["links"]))
        d = _stepping(m)
        ratios, seconds = [], []
        for _ in range(ROUNDS):
            base = _burst(default_model, default_data)
            seconds.append(_burst(m, d))
            ratios.append(base / seconds[-1])
        row["steps_per_s"] = RATE_STEPS / min(seconds)
        row["step_rate_ratio"] = float(np.median(ratios))
        row["sim_rate_ratio"] = row["step_rate_ratio"] * row["timestep_ms"] / DEFAULT_ROW[1]


def run_row(row: tuple) -> tuple[dict, dict]:
    m = build(row)
    out = {"integrator": row[0], "timestep_ms": row[1], "links": row[2]}
    out["stability"] = stability(m)
    out["stable"] = all(out["stability"].values())
    paths = {}
    if not (out["stability"]["all_chambers"] and out["stability"]["one_chamber"]):
        out["status"] = "unstable"
        return out, paths
    try:
        ctl = CCController(m, chamber_map=identify_module.identify(m))
        for name, run in (("imitation", imitation), ("sweep", sweep)):
            _, result = run(m, ctl)
            paths[name] = result.pop("path")
            out[name] = result
        out["status"] = "ok"
    except (SimulationUnstableError, RuntimeError) as error:  # identify raises RuntimeError
        out["status"] = f"unstable: {error}"
        paths = {}
    return out, paths


def path_error(a: np.ndarray, b: np.ndarray) -> dict:
    gap = 1e3 * np.linalg.norm(a - b, axis=-1)
    return {"max_mm": float(gap.max()), "rms_mm": float(np.sqrt(np.mean(gap**2)))}


def compare(rows: dict, paths: dict) -> None:
    """Errors against the reference, their change from the default's, the path change, in place.

    Two readings of the rule (``TIP_TOLERANCE_MM``): ``passes_error_rule``, the tip error
    against the reference grows by less than the tolerance over the default's (the issue's
    wording), and the stricter ``passes_path_rule``, the tip path itself moves by less than
    it from the default's; both on the imitation and the sweep, max over the run, and stable
    in every case (jammed included).  Only rows cheaper than the default are candidates.
    """
    ref, dflt = key(REFERENCE), key(DEFAULT_ROW)
    base = rows[dflt]
    for name, row in rows.items():
        if row["status"] != "ok":
            continue
        row["passes_error_rule"] = row["passes_path_rule"] = bool(row["stable"])
        for part in ("imitation", "sweep"):
            here = paths[f"{name}|{part}"]
            row[part]["vs_reference"] = path_error(here, paths[f"{ref}|{part}"])
            row[part]["vs_default"] = path_error(here, paths[f"{dflt}|{part}"])
            default_error = path_error(paths[f"{dflt}|{part}"], paths[f"{ref}|{part}"])
            change = row[part]["vs_reference"]["max_mm"] - default_error["max_mm"]
            row[part]["error_change_mm"] = change
            row["passes_error_rule"] &= change < TIP_TOLERANCE_MM
            row["passes_path_rule"] &= row[part]["vs_default"]["max_mm"] < TIP_TOLERANCE_MM
        row["imitation"]["reward_change"] = row["imitation"]["reward"] - base["imitation"]["reward"]


def run_grid(out: Path, force: bool) -> dict:
    json_path, npz_path = out / "timestep_study.json", out / "timestep_paths.npz"
    rows, paths = {}, {}
    if not force and json_path.is_file() and npz_path.is_file():
        old = json.loads(json_path.read_text()).get("grid", {})
        if old.get("settings") == json.loads(json.dumps(SETTINGS)):
            rows = old["rows"]
            with np.load(npz_path) as blob:
                paths = {name: blob[name] for name in blob.files}
    for row in GRID:
        name = key(row)
        if name in rows:
            continue
        start = time.perf_counter()
        rows[name], new = run_row(row)
        paths.update({f"{name}|{part}": path for part, path in new.items()})
        print(f"  {name}: {rows[name]['status']} ({time.perf_counter() - start:.0f} s)", flush=True)
        atomic_write_npz(npz_path, **paths)
        save(out, {"grid": {"settings": SETTINGS, "rows": rows}})
    compare(rows, paths)
    throughput(rows)
    return {"settings": SETTINGS, "rows": rows}


def save(out: Path, part: dict) -> None:
    path = out / "timestep_study.json"
    blob = json.loads(path.read_text()) if path.is_file() else {}
    blob.update(part)
    atomic_write_json(path, blob)


def _num(value, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def grid_table(grid: dict) -> str:
    lines = [
        "| integrator | dt (ms) | links | stable: all, one, jammed | imitation error vs ref,"
        " max (mm) | change from default's (mm) | sweep error vs ref, max (mm) | change from"
        " default's (mm) | path change from default, imitation / sweep, max (mm) | imitation"
        " reward change | sweep tracking RMS (mm) | steps/s ratio | sim-s per wall-s ratio |"
        " rule: error / path |",
        "|" + " --- |" * 14,
    ]
    for row in grid["rows"].values():
        stab = ", ".join("ok" if row["stability"][c] else "FAIL" for c in row["stability"])
        head = f"| {row['integrator']} | {row['timestep_ms']:.4g} | {row['links']} | {stab} |"
        ratios = f" {row['step_rate_ratio']:.2f} | {row['sim_rate_ratio']:.2f} |"
        if row["status"] != "ok":
            lines.append(head + f" {row['status'][:60]} |" + " - |" * 7 + ratios + " no / no |")
            continue
        im, sw = row["imitation"], row["sweep"]
        rules = " / ".join(
            "yes" if row[r] else "no" for r in ("passes_error_rule", "passes_path_rule")
        )
        lines.append(
            head
            + f" {im['vs_reference']['max_mm']:.3f} | {im['error_change_mm']:+.3f} |"
            + f" {sw['vs_reference']['max_mm']:.3f} | {sw['error_change_mm']:+.3f} |"
            + f" {im['vs_default']['max_mm']:.3f} / {sw['vs_default']['max_mm']:.3f} |"
            + f" {im['reward_change']:+.5f} | {sw['tracking_rms_mm']:.3f} |"
            + ratios
            + f" {rules} |"
        )
    return "\n".join(lines) + "\n"


def into_doc(doc: Path, blocks: dict) -> None:
    """Replace the text between ``<!-- timestep_study:NAME -->`` and ``<!-- /timestep_study:NAME
    -->`` in ``doc`` by each block (the markers stay)."""
    text = doc.read_text()
    for name, block in blocks.items():
        start, end = f"<!-- timestep_study:{name} -->", f"<!-- /timestep_study:{name} -->"
        if start not in text or end not in text:
            raise SystemExit(f"timestep_study: {doc} has no {start} ... {end} markers")
        head, rest = text.split(start, 1)
        text = head + start + "\n" + block + end + rest.split(end, 1)[1]
    atomic_write_text(doc, text)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/studies"))
    parser.add_argument("--part", nargs="+", choices=("cost", "grid"))
    parser.add_argument("--force", action="store_true", help="recompute the grid rows in --out")
    parser.add_argument("--doc", type=Path, help="also write the tables into this file's markers")
    args = parser.parse_args(argv)
    parts = args.part or ["cost", "grid"]
    tables = {}
    if "cost" in parts:
        m = model.load_model()
        ctl = CCController(m)
        records = {
            name: run(m, ctl)[0] for name, run in (("imitation", imitation), ("sweep", sweep))
        }
        cost = timestep_cost.cost_study(m, records, replay_tips)
        save(args.out, {"cost": cost})
        tables["cost"] = timestep_cost.cost_tables(cost)
    if "grid" in parts:
        grid = run_grid(args.out, args.force)
        save(args.out, {"grid": grid})
        tables["grid"] = grid_table(grid)
    text = "\n".join(tables.values())
    print(text)
    atomic_write_text(args.out / "timestep_study.md", text)
    if args.doc is not None:
        into_doc(args.doc, tables)
    print(f"wrote {args.out / 'timestep_study.json'} and {args.out / 'timestep_study.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

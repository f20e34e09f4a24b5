"""Fixed against spatial chamber tendons: the tip in closed loop, the cost of ``mj_step``.

``SimParams.chamber_tendon`` is a modelling choice (its comment, ``stiffflop_sim/
tendon_moments.py``).  For each of "fixed" (the default) and "spatial", at the default time
step and at the 0.25 ms reference step of the time-step study, the model is generated and its
chamber map identified in memory (nothing written to ``models/``), then run as
``scripts/timestep_study.py`` runs its rows: the octopus-imitation rollout (the experiment's
physics evaluator, its reward and goal distances) and the sweep demo (the tip-error
regression's).  The tables give, per part, the tip path's change between the two tendons at
each step (max and RMS on a 10 ms grid), each one's error against its own 0.25 ms run, the
tracking error and the reward; and bare ``mj_step`` steps per CPU second of each default-step
model, as the median ratio over interleaved rounds.

Usage: ``nice -n 10 python scripts/tendon_study.py [--out DIR]``: writes ``tendon_study.json``
and ``tendon_study.md`` into ``--out`` (default ``results/studies/``).  Deterministic but for
the timings.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from stiffflop_sim.atomic import atomic_write_json, atomic_write_text
from stiffflop_sim.control.controller import CCController
from stiffflop_sim.model import generator as model
from stiffflop_sim.params import CHAMBER_TENDONS, DEFAULT
from stiffflop_sim.physics import identify as identify_module

sys.path.insert(0, str(Path(__file__).resolve().parent))
import timestep_study as study  # noqa: E402  (the rollouts, paths and timing of the rows)

REFERENCE_STEP = study.REFERENCE[1] * 1e-3  # s
STEPS = (DEFAULT.sim.timestep, REFERENCE_STEP)
PARTS = ("imitation", "sweep")


def build(tendon: str, timestep: float):
    return model.build_model(DEFAULT.replace(sim__chamber_tendon=tendon, sim__timestep=timestep))


def run(tendon: str, timestep: float) -> tuple[dict, dict]:
    m = build(tendon, timestep)
    ctl = CCController(m, chamber_map=identify_module.identify(m))
    results, paths = {}, {}
    for part, rollout in (("imitation", study.imitation), ("sweep", study.sweep)):
        _, result = rollout(m, ctl)
        paths[part] = result.pop("path")
        result.pop("wall_s")
        results[part] = result
    return results, paths


def cost() -> dict:
    """Bare mj_step steps per CPU second of each tendon's default-step model, and the ratio."""
    models = {tendon: build(tendon, DEFAULT.sim.timestep) for tendon in CHAMBER_TENDONS}
    data = {tendon: study._stepping(m) for tendon, m in models.items()}  # noqa: SLF001
    seconds = {tendon: [] for tendon in models}
    for _ in range(study.ROUNDS):
        for tendon, m in models.items():
            seconds[tendon].append(study._burst(m, data[tendon]))  # noqa: SLF001
    ratios = np.array(seconds["spatial"]) / np.array(seconds["fixed"])
    return {
        "steps_per_cpu_s": {t: study.RATE_STEPS / min(s) for t, s in seconds.items()},
        "fixed_over_spatial": float(np.median(ratios)),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("results/studies"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows, paths = {}, {}
    for tendon in CHAMBER_TENDONS:
        for timestep in STEPS:
            name = f"{tendon}/{1e3 * timestep:g}ms"
            rows[name], paths[name] = run(tendon, timestep)
            print(f"  {name}: done", flush=True)
    comparison = {}
    for timestep in STEPS:
        ms = f"{1e3 * timestep:g}ms"
        comparison[ms] = {
            part: study.path_error(paths[f"fixed/{ms}"][part], paths[f"spatial/{ms}"][part])
            for part in PARTS
        }
    ref = f"{1e3 * REFERENCE_STEP:g}ms"
    for tendon in CHAMBER_TENDONS:
        name = f"{tendon}/{1e3 * DEFAULT.sim.timestep:g}ms"
        for part in PARTS:
            rows[name][part]["vs_own_reference"] = study.path_error(
                paths[name][part], paths[f"{tendon}/{ref}"][part]
            )
    blob = {"rows": rows, "fixed_vs_spatial": comparison, "cost": cost()}
    atomic_write_json(args.out / "tendon_study.json", blob)
    atomic_write_text(args.out / "tendon_study.md", table(blob))
    print(table(blob))
    return 0


def table(blob: dict) -> str:
    lines = [
        "| step | part | fixed vs spatial, max / RMS mm |",
        "| --- | --- | --- |",
    ]
    for ms, parts in blob["fixed_vs_spatial"].items():
        for part, err in parts.items():
            lines.append(f"| {ms} | {part} | {err['max_mm']:.3f} / {err['rms_mm']:.3f} |")
    lines += [
        "",
        "| row | imitation reward | goal distances mm | imitation tracking RMS mm "
        "| sweep tracking RMS / max mm | vs own 0.25 ms: imitation / sweep max mm |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for name, row in blob["rows"].items():
        imi, swp = row["imitation"], row["sweep"]
        own = [row[p].get("vs_own_reference", {}).get("max_mm") for p in PARTS]
        own_text = " / ".join("-" if v is None else f"{v:.3f}" for v in own)
        lines.append(
            f"| {name} | {imi['reward']:.4f} | "
            + ", ".join(f"{d:.2f}" for d in imi["goal_distance_mm"])
            + f" | {imi['tracking_rms_mm']:.3f} | {swp['tracking_rms_mm']:.3f} / "
            f"{swp['tracking_max_mm']:.3f} | {own_text} |"
        )
    cost = blob["cost"]
    lines += [
        "",
        "bare mj_step at the default step: "
        + ", ".join(f"{t} {v:,.0f} steps/CPU s" for t, v in cost["steps_per_cpu_s"].items())
        + f"; fixed / spatial = {cost['fixed_over_spatial']:.2f} (median of "
        f"{study.ROUNDS} interleaved rounds)",
    ]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())

"""Segment-count convergence study: how many links per module does the chain need?

Criterion (the model issue): under a fixed load, the tip of the chain with N links
per module must lie within 1 % of the tip of a chain 4x finer (4N links),

    e_disp(N) = |tip_N - tip_4N| / |tip_4N - tip_rest|   (relative to the tip displacement)
    e_len(N)  = |tip_N - tip_4N| / (n_modules L0)        (relative to the arm length)

with tip_rest = (0, 0, n_modules L0), the straight reference pose. Both are also
given against the finest chain (64 links per module). The chosen N is the smallest
that passes 1 % on e_disp for every load.

Loads (chamber pressures held constant until the arm is at rest):

- ``bend``:    m1_chamber0 at p_max, gravity off;
- ``hanging``: m1_chamber0 at p_max / 2, gravity on (the arm hangs from its mount);
- ``oblique``: m1_chamber1 at p_max and m2_chamber2 at p_max / 2, gravity on (a bend
  off the hinge planes, through both modules).

Statics do not depend on the time step or the damping, so every chain settles with
``damping_time = --settle-tau`` (50 ms: close to critical damping of the first mode,
so it settles in about 1.3 s instead of 5 s) and a time step that starts at 1 ms and
is halved if MuJoCo warns. "At rest" is max |qvel| < 1e-7. The throughput column is
bare ``mj_step`` of the default-parameter chain (dt = 1 ms, tau = 10 ms, gravity on,
zero ctrl) on this machine.

Usage: ``python scripts/convergence_study.py [--out DIR] [--segments 4 6 8 ...]``.
Writes ``convergence_study.json`` and ``convergence_study.png`` into ``--out``
(default ``results/studies/``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from stiffflop_sim.atomic import atomic_write  # noqa: E402
from stiffflop_sim.model import generator as model  # noqa: E402
from stiffflop_sim.params import DEFAULT, RobotParams  # noqa: E402
from stiffflop_sim.physics.layout import ArmLayout  # noqa: E402

SEGMENTS = (4, 6, 8, 10, 12, 16)
REFERENCE_SEGMENTS = 64
REFINEMENT = 4
TOLERANCE = 0.01
REST_QVEL = 1e-7  # m/s or rad/s
MAX_SETTLE_TIME = 20.0  # s
LOADS = {
    # name: (gravity on, {(module, chamber): fraction of p_max})
    "bend": (False, {(1, 0): 1.0}),
    "hanging": (True, {(1, 0): 0.5}),
    "oblique": (True, {(1, 1): 1.0, (2, 2): 0.5}),
}


class StudyError(RuntimeError):
    """A chain did not settle or went unstable."""


def _warned(d: mujoco.MjData) -> dict[str, int]:
    return {
        mujoco.mjtWarning(w).name: d.warning[w].number
        for w in range(mujoco.mjtWarning.mjNWARNING)
        if d.warning[w].number
    }


def settle_tip(params: RobotParams, pressures: dict[tuple[int, int], float]) -> dict:
    """Hold ``pressures`` ((module, chamber) -> Pa) until at rest; tip in the base frame."""
    timestep = params.sim.timestep
    for _ in range(4):
        m = model.build_model(params.replace(sim__timestep=timestep))
        layout = ArmLayout(m)
        d = mujoco.MjData(m)
        grid = np.zeros((layout.n_modules, 3))
        for (module, chamber), pressure in pressures.items():
            grid[module - 1, chamber] = pressure
        d.ctrl[:] = layout.ctrl_from_pressures(grid)
        start = time.perf_counter()
        while d.time < MAX_SETTLE_TIME and not _warned(d):
            for _ in range(50):
                mujoco.mj_step(m, d)
            if np.abs(d.qvel).max() < REST_QVEL:
                break
        if _warned(d):
            timestep /= 2.0  # statics do not depend on dt: retry finer
            continue
        qvel = float(np.abs(d.qvel).max())
        if qvel >= REST_QVEL:
            raise StudyError(
                f"N={params.sim.segments_per_module}: max |qvel|={qvel:.2e} "
                f"after {d.time:.1f} s; not at rest"
            )
        return {
            "tip": layout.tip_position(d).tolist(),
            "timestep": timestep,
            "settle_time": d.time,
            "wall_time": time.perf_counter() - start,
            "max_qvel": qvel,
        }
    raise StudyError(f"N={params.sim.segments_per_module}: unstable down to dt={timestep} s")


def step_rate(segments: int, *, steps: int = 2000) -> float:
    """Bare mj_step throughput (steps/s) of the default chain with ``segments`` links."""
    m = model.build_model(DEFAULT.replace(sim__segments_per_module=segments))
    d = mujoco.MjData(m)
    steps = max(200, steps * 10 // segments)
    for _ in range(50):
        mujoco.mj_step(m, d)
    best = float("inf")
    for _ in range(3):  # best of 3: the machine may be shared
        start = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(m, d)
        best = min(best, time.perf_counter() - start)
    return steps / best


def run_study(segments: list[int], *, settle_tau: float) -> dict:
    chains = sorted(set(segments) | {REFINEMENT * n for n in segments} | {REFERENCE_SEGMENTS})
    p_max = DEFAULT.module.max_pressure
    arm_length = DEFAULT.n_modules * DEFAULT.module.rest_length
    tip_rest = np.array([0.0, 0.0, arm_length])
    settled: dict[str, dict[int, dict]] = {}
    for load, (gravity_on, fractions) in LOADS.items():
        pressures = {key: fraction * p_max for key, fraction in fractions.items()}
        settled[load] = {}
        for n in chains:
            params = DEFAULT.replace(
                sim__segments_per_module=n,
                sim__gravity=DEFAULT.sim.gravity if gravity_on else 0.0,
                material__damping_time=settle_tau,
            )
            settled[load][n] = settle_tip(params, pressures)
            print(
                f"  settled {load:8s} N={n:3d} in {settled[load][n]['wall_time']:5.1f} s",
                file=sys.stderr,
            )
    rows = []
    for n in segments:
        row = {
            "segments_per_module": n,
            "nv": 3 * n * DEFAULT.n_modules,
            "steps_per_s": step_rate(n),
            "loads": {},
        }
        for load in LOADS:
            tip = np.array(settled[load][n]["tip"])
            entry = dict(settled[load][n])
            for label, ref_n in (("4N", REFINEMENT * n), ("ref", REFERENCE_SEGMENTS)):
                ref = np.array(settled[load][ref_n]["tip"])
                gap = float(np.linalg.norm(tip - ref))
                entry[f"error_{label}_m"] = gap
                entry[f"error_{label}_disp"] = gap / float(np.linalg.norm(ref - tip_rest))
                entry[f"error_{label}_length"] = gap / arm_length
            row["loads"][load] = entry
        row["passes"] = all(row["loads"][ld]["error_4N_disp"] <= TOLERANCE for ld in LOADS)
        rows.append(row)
    passing = [row["segments_per_module"] for row in rows if row["passes"]]
    # error ~ C N^-order on the 4N criterion: the N at which each load would reach 1 %
    order_fit = {}
    n = np.array([row["segments_per_module"] for row in rows], dtype=float)
    for load in LOADS:
        err = np.array([row["loads"][load]["error_4N_disp"] for row in rows])
        if len(n) >= 2 and (err > 0).all():
            slope, intercept = np.polyfit(np.log(n), np.log(err), 1)
            order_fit[load] = {
                "order": float(-slope),
                "n_for_tolerance": float(np.exp((intercept - np.log(TOLERANCE)) / -slope)),
            }
    return {
        "criterion": "|tip_N - tip_4N| / |tip_4N - tip_rest| <= 1 % for every load",
        "tolerance": TOLERANCE,
        "loads": {
            name: {
                "gravity": g,
                "pressures_fraction_of_p_max": {f"m{m}_chamber{k}": f for (m, k), f in fr.items()},
            }
            for name, (g, fr) in LOADS.items()
        },
        "settle_damping_time_s": settle_tau,
        "rest_qvel": REST_QVEL,
        "mujoco_version": mujoco.__version__,
        "default_segments_per_module": DEFAULT.sim.segments_per_module,
        "chosen_segments_per_module": min(passing) if passing else None,
        "rows": rows,
        "power_law_fit": order_fit,
        "chains": {load: {str(n): v for n, v in by_n.items()} for load, by_n in settled.items()},
    }


def print_table(result: dict) -> None:
    loads = list(LOADS)
    header = (
        f"{'N':>3} {'nv':>4} {'steps/s':>8} "
        + " ".join(f"{ld + ' disp%':>13} {ld + ' L%':>11}" for ld in loads)
        + "  pass  dt(ms)"
    )
    print(header)
    for row in result["rows"]:
        cells = " ".join(
            f"{100 * row['loads'][ld]['error_4N_disp']:13.3f} "
            f"{100 * row['loads'][ld]['error_4N_length']:11.3f}"
            for ld in loads
        )
        dts = "/".join(f"{1e3 * row['loads'][ld]['timestep']:g}" for ld in loads)
        print(
            f"{row['segments_per_module']:3d} {row['nv']:4d} {row['steps_per_s']:8.0f} "
            f"{cells}  {'yes' if row['passes'] else 'no ':4s}  {dts}"
        )
    print(
        "errors vs the 64-link chain, % of tip displacement: "
        + "; ".join(
            f"N={row['segments_per_module']}: "
            + "/".join(f"{100 * row['loads'][ld]['error_ref_disp']:.2f}" for ld in loads)
            for row in result["rows"]
        )
    )
    for load, fit in result["power_law_fit"].items():
        print(
            f"fit {load}: error ~ N^-{fit['order']:.2f}, reaches 1 % at N ~ "
            f"{fit['n_for_tolerance']:.1f}"
        )
    print(
        f"errors vs 4N; chosen N (smallest passing 1 % of displacement, all loads): "
        f"{result['chosen_segments_per_module']}"
    )


def plot(result: dict, path: Path) -> None:
    fig, (ax_err, ax_rate) = plt.subplots(1, 2, figsize=(11, 4.2))
    n = np.array([row["segments_per_module"] for row in result["rows"]])
    for load, colour in zip(LOADS, ("tab:blue", "tab:orange", "tab:green"), strict=False):
        disp = [100 * row["loads"][load]["error_4N_disp"] for row in result["rows"]]
        length = [100 * row["loads"][load]["error_4N_length"] for row in result["rows"]]
        ax_err.loglog(n, disp, "o-", color=colour, label=f"{load}: / tip displacement")
        ax_err.loglog(n, length, "s--", color=colour, alpha=0.6, label=f"{load}: / arm length")
    ax_err.axhline(100 * TOLERANCE, color="k", lw=0.8, ls=":", label="1 %")
    ax_err.set_xlabel("links per module N")
    ax_err.set_ylabel(r"$|tip_N - tip_{4N}|$ (%)")
    ax_err.set_title("tip convergence, N vs 4N")
    ax_err.set_xticks(n, [str(v) for v in n])
    ax_err.legend(fontsize=7)
    ax_rate.semilogy(n, [row["steps_per_s"] for row in result["rows"]], "o-", color="k")
    ax_rate.set_xlabel("links per module N")
    ax_rate.set_ylabel("bare mj_step (steps/s)")
    ax_rate.set_title(f"throughput (MuJoCo {result['mujoco_version']})")
    ax_rate.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"))
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/studies"))
    parser.add_argument("--segments", type=int, nargs="+", default=list(SEGMENTS))
    parser.add_argument(
        "--settle-tau",
        type=float,
        default=0.05,
        help="damping_time (s) used only to settle faster (default 0.05)",
    )
    args = parser.parse_args(argv)
    try:
        if any(n < 2 for n in args.segments):
            raise ValueError(f"--segments {args.segments}: every N must be >= 2")
        if not args.settle_tau > 0:
            raise ValueError(f"--settle-tau={args.settle_tau} s must be > 0")
        result = run_study(sorted(set(args.segments)), settle_tau=args.settle_tau)
    except (ValueError, StudyError) as exc:
        print(f"convergence_study: {exc}", file=sys.stderr)
        return 2
    print_table(result)
    text = json.dumps(result, indent=2)
    atomic_write(args.out / "convergence_study.json", lambda tmp: Path(tmp).write_text(text))
    plot(result, args.out / "convergence_study.png")
    print(f"wrote {args.out / 'convergence_study.json'} and {args.out / 'convergence_study.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Time-step and damping study: stability, accuracy and cost of the default chain.

Part 1, integrator and time step (default N links per module, default damping):
for dt in {0.25, 0.5, 1, 2, 4} ms with ``implicitfast`` and for ``euler`` at 1 ms,

- stability: 2 s from ``home`` with gravity on under (i) m1_chamber0 at p_max and
  (ii) all chambers of every module at p_max; stable means no MuJoCo warning, finite
  state and simulated time that never resets (MuJoCo resets on bad qacc);
- accuracy: tip trajectory for a pressure step (m1_chamber0 and m2_chamber1 from 0 to
  p_max / 2 at t = 0, 1 s, gravity on), sampled every 4 ms; error = max and RMS
  |tip - tip_ref| against the 0.25 ms implicitfast run;
- cost: bare ``mj_step`` steps/s and the real-time factor steps/s * dt.

Part 2, Kelvin-Voigt retardation time tau in {2.5, 5, 10, 20} ms at dt = 1 ms:
the same stability cases, and the first bending mode of the hanging arm:

- released bend: settle with m1_chamber0 at 20 kPa (beta ~ 0.2 rad), release (ctrl
  0) and record the tip x; log decrement delta = ln(x_n / x_(n+1)) over successive
  maxima, zeta = delta / sqrt(4 pi^2 + delta^2), frequency from the peak spacing;
- linearisation: eigenvalues of ``mjd_transitionFD`` at rest, s = ln(lambda) / dt;
  the oscillatory mode of lowest frequency gives f1 and zeta1 (Kelvin-Voigt theory:
  zeta_n = omega_n tau / 2).

Usage: ``python scripts/timestep_study.py [--out DIR]``. Writes ``timestep_study.json``
and ``timestep_study.png`` into ``--out`` (default ``results/studies/``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from stiffflop_sim import model  # noqa: E402
from stiffflop_sim.atomic import atomic_write  # noqa: E402
from stiffflop_sim.params import DEFAULT, RobotParams  # noqa: E402
from stiffflop_sim.robot import ArmLayout  # noqa: E402

TIMESTEPS_MS = (0.25, 0.5, 1.0, 2.0, 4.0)
DAMPING_TIMES_MS = (2.5, 5.0, 10.0, 20.0)
STABILITY_DURATION = 2.0  # s
STEP_DURATION = 1.0  # s
SAMPLE_PERIOD = 0.004  # s, common grid of all time steps
RELEASE_PRESSURE = 20e3  # Pa
RELEASE_DURATION = 2.0  # s


def _warned(d: mujoco.MjData) -> dict[str, int]:
    return {
        mujoco.mjtWarning(w).name: d.warning[w].number
        for w in range(mujoco.mjtWarning.mjNWARNING)
        if d.warning[w].number
    }


def _pressures(layout: ArmLayout, entries: dict[tuple[int, int], float]) -> np.ndarray:
    grid = np.zeros((layout.n_modules, 3))
    for (module, chamber), pressure in entries.items():
        grid[module - 1, chamber] = pressure
    return layout.ctrl_from_pressures(grid)


def stability(m: mujoco.MjModel) -> dict[str, dict]:
    """2 s from home at p_max on m1_chamber0 and on every chamber; gravity as in ``m``."""
    layout = ArmLayout(m)
    p_max = float(layout.max_pressure.max())
    cases = {
        "one_chamber": _pressures(layout, {(1, 0): p_max}),
        "all_chambers": np.full(m.nu, p_max),
    }
    out = {}
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
    for name, ctrl in cases.items():
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, key)
        d.ctrl[:] = ctrl
        nstep = round(STABILITY_DURATION / m.opt.timestep)
        reset = False
        for step in range(nstep):
            mujoco.mj_step(m, d)
            if abs(d.time - (step + 1) * m.opt.timestep) > 1e-9:
                reset = True
                break
        finite = bool(np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all())
        warnings = _warned(d)
        out[name] = {
            "stable": finite and not warnings and not reset,
            "warnings": warnings,
            "finite": finite,
            "time_reset": reset,
        }
    return out


def step_response(m: mujoco.MjModel) -> np.ndarray:
    """Tip (base frame) every SAMPLE_PERIOD for a pressure step from rest, (n_samples, 3)."""
    layout = ArmLayout(m)
    p_half = 0.5 * float(layout.max_pressure.max())
    d = mujoco.MjData(m)
    d.ctrl[:] = _pressures(layout, {(1, 0): p_half, (2, 1): p_half})
    per_sample = round(SAMPLE_PERIOD / m.opt.timestep)
    tips = [layout.tip_position(d).copy()]
    for _ in range(round(STEP_DURATION / SAMPLE_PERIOD)):
        for _ in range(per_sample):
            mujoco.mj_step(m, d)
        tips.append(layout.tip_position(d).copy())
    return np.array(tips)


def step_rate(m: mujoco.MjModel, *, steps: int = 2000, repeats: int = 3) -> float:
    """Bare mj_step steps/s, best of ``repeats`` (the machine may be shared)."""
    d = mujoco.MjData(m)
    for _ in range(100):
        mujoco.mj_step(m, d)
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(m, d)
        best = min(best, time.perf_counter() - start)
    return steps / best


def released_bend(m: mujoco.MjModel) -> dict:
    """Log decrement of the tip x after releasing a small bend (hanging arm)."""
    layout = ArmLayout(m)
    d = mujoco.MjData(m)
    d.ctrl[:] = _pressures(layout, {(1, 0): RELEASE_PRESSURE})
    while d.time < 10.0:
        for _ in range(100):
            mujoco.mj_step(m, d)
        if np.abs(d.qvel).max() < 1e-8:
            break
    d.ctrl[:] = 0.0
    start_time = d.time
    times, xs = [], []
    for _ in range(round(RELEASE_DURATION / m.opt.timestep)):
        mujoco.mj_step(m, d)
        times.append(d.time - start_time)
        xs.append(layout.tip_position(d)[0])
    times, xs = np.array(times), np.array(xs)
    interior = (xs[1:-1] > xs[:-2]) & (xs[1:-1] >= xs[2:]) & (xs[1:-1] > 0.0)
    peaks = np.flatnonzero(interior) + 1
    # keep peaks well above round-off
    peaks = peaks[xs[peaks] > 1e-4 * abs(xs[0])]
    result = {
        "x0_m": float(xs[0]),
        "peak_times_s": times[peaks].tolist(),
        "peak_x_m": xs[peaks].tolist(),
        "log_decrement": None,
        "zeta": None,
        "frequency_hz": None,
    }
    if len(peaks) >= 2:
        delta = float(np.mean(np.log(xs[peaks[:-1]] / xs[peaks[1:]])))
        result["log_decrement"] = delta
        result["zeta"] = delta / math.sqrt(4.0 * math.pi**2 + delta**2)
        result["frequency_hz"] = float(1.0 / np.mean(np.diff(times[peaks])))
    result["trace"] = {"t": times[::10].tolist(), "x": xs[::10].tolist()}
    return result


def first_mode(m: mujoco.MjModel) -> dict:
    """Lowest-frequency oscillatory mode of the linearised step map at rest (ctrl 0)."""
    d = mujoco.MjData(m)
    while d.time < 10.0:  # rest under gravity
        for _ in range(100):
            mujoco.mj_step(m, d)
        if np.abs(d.qvel).max() < 1e-9:
            break
    n = 2 * m.nv + m.na
    a_matrix = np.zeros((n, n))
    mujoco.mjd_transitionFD(m, d, 1e-7, True, a_matrix, None, None, None)
    s = np.log(np.linalg.eigvals(a_matrix).astype(complex)) / m.opt.timestep
    oscillatory = s[s.imag > 1e-6]
    if len(oscillatory) == 0:
        return {"frequency_hz": None, "zeta": None}
    s1 = oscillatory[np.argmin(np.abs(oscillatory))]
    omega = abs(s1)
    return {
        "frequency_hz": float(s1.imag / (2 * math.pi)),
        "zeta": float(-s1.real / omega),
        "omega_n_rad_s": float(omega),
    }


def _params(**changes) -> RobotParams:
    return DEFAULT.replace(**changes)


def run_study() -> dict:
    timestep_rows = []
    runs = [("implicitfast", dt) for dt in TIMESTEPS_MS] + [("euler", 1.0)]
    reference = None
    for integrator, dt_ms in runs:
        m = model.build_model(_params(sim__integrator=integrator, sim__timestep=dt_ms * 1e-3))
        row = {"integrator": integrator, "timestep_ms": dt_ms, "stability": stability(m)}
        row["stable"] = all(case["stable"] for case in row["stability"].values())
        tips = step_response(m)
        if reference is None:
            reference = tips  # the first run is implicitfast at 0.25 ms
        finite = np.isfinite(tips).all()
        gap = np.linalg.norm(tips - reference, axis=-1) if finite else np.full(len(tips), np.inf)
        row["step_error_max_mm"] = float(1e3 * gap.max())
        row["step_error_rms_mm"] = float(1e3 * np.sqrt(np.mean(gap**2)))
        row["step_tip_final_mm"] = (1e3 * tips[-1]).tolist()
        row["step_peak_displacement_mm"] = float(
            1e3 * np.linalg.norm(reference - reference[0], axis=-1).max()
        )
        row["steps_per_s"] = step_rate(m)
        row["realtime_factor"] = row["steps_per_s"] * dt_ms * 1e-3
        row["step_trace_x_mm"] = (1e3 * tips[:, 0]).tolist()
        timestep_rows.append(row)
        print(f"  {integrator} {dt_ms} ms done", file=sys.stderr)
    damping_rows = []
    for tau_ms in DAMPING_TIMES_MS:
        m = model.build_model(_params(material__damping_time=tau_ms * 1e-3))
        row = {"damping_time_ms": tau_ms, "stability": stability(m)}
        row["stable"] = all(case["stable"] for case in row["stability"].values())
        row["released_bend"] = released_bend(m)
        row["linearised_first_mode"] = first_mode(m)
        omega = row["linearised_first_mode"].get("omega_n_rad_s")
        row["kelvin_voigt_zeta1"] = None if omega is None else omega * tau_ms * 1e-3 / 2.0
        damping_rows.append(row)
        print(f"  tau {tau_ms} ms done", file=sys.stderr)
    return {
        "segments_per_module": DEFAULT.sim.segments_per_module,
        "default_timestep_ms": 1e3 * DEFAULT.sim.timestep,
        "default_damping_time_ms": 1e3 * DEFAULT.material.damping_time,
        "sample_period_s": SAMPLE_PERIOD,
        "mujoco_version": mujoco.__version__,
        "timesteps": timestep_rows,
        "damping": damping_rows,
    }


def print_tables(result: dict) -> None:
    print(
        f"N = {result['segments_per_module']} links per module, tau = "
        f"{result['default_damping_time_ms']:g} ms"
    )
    print(
        f"{'integrator':12s} {'dt(ms)':>6} {'1 chamber':>9} {'all':>5} {'err max(mm)':>11} "
        f"{'err rms(mm)':>11} {'steps/s':>8} {'x realtime':>10}"
    )
    for row in result["timesteps"]:
        stab = row["stability"]
        print(
            f"{row['integrator']:12s} {row['timestep_ms']:6g} "
            f"{'ok' if stab['one_chamber']['stable'] else 'FAIL':>9} "
            f"{'ok' if stab['all_chambers']['stable'] else 'FAIL':>5} "
            f"{row['step_error_max_mm']:11.4f} {row['step_error_rms_mm']:11.4f} "
            f"{row['steps_per_s']:8.0f} {row['realtime_factor']:10.1f}"
        )
    print(
        f"\n{'tau(ms)':>7} {'stable':>6} {'f1 (Hz)':>8} {'delta':>7} {'zeta':>7} "
        f"{'f1 lin':>7} {'zeta lin':>8} {'zeta KV':>8}"
    )
    for row in result["damping"]:
        rb, lin = row["released_bend"], row["linearised_first_mode"]

        def fmt(value, spec):
            return format(value, spec) if value is not None else "-".rjust(len(format(0.0, spec)))

        print(
            f"{row['damping_time_ms']:7g} {'ok' if row['stable'] else 'FAIL':>6} "
            f"{fmt(rb['frequency_hz'], '8.3f')} {fmt(rb['log_decrement'], '7.3f')} "
            f"{fmt(rb['zeta'], '7.4f')} {fmt(lin['frequency_hz'], '7.3f')} "
            f"{fmt(lin['zeta'], '8.4f')} {fmt(row['kelvin_voigt_zeta1'], '8.4f')}"
        )


def plot(result: dict, path: Path) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    t = np.arange(len(result["timesteps"][0]["step_trace_x_mm"])) * result["sample_period_s"]
    for row in result["timesteps"]:
        axes[0].plot(
            t, row["step_trace_x_mm"], label=f"{row['integrator']} {row['timestep_ms']:g} ms"
        )
    axes[0].set_xlabel("t (s)")
    axes[0].set_ylabel("tip x (mm)")
    axes[0].set_title("pressure step (m1_chamber0, m2_chamber1 at p_max/2)")
    axes[0].legend(fontsize=7)
    implicit = [row for row in result["timesteps"] if row["integrator"] == "implicitfast"][1:]
    axes[1].loglog(
        [r["timestep_ms"] for r in implicit],
        [r["step_error_max_mm"] for r in implicit],
        "o-",
        label="max |tip - tip(0.25 ms)|",
    )
    axes[1].loglog(
        [r["timestep_ms"] for r in implicit],
        [r["step_error_rms_mm"] for r in implicit],
        "s--",
        label="RMS",
    )
    axes[1].set_xlabel("dt (ms), implicitfast")
    axes[1].set_ylabel("tip error (mm)")
    axes[1].set_title("step-response error vs 0.25 ms")
    axes[1].legend(fontsize=7)
    for row in result["damping"]:
        trace = row["released_bend"]["trace"]
        axes[2].plot(
            trace["t"], 1e3 * np.array(trace["x"]), label=f"tau {row['damping_time_ms']:g} ms"
        )
    axes[2].set_xlabel("t after release (s)")
    axes[2].set_ylabel("tip x (mm)")
    axes[2].set_title("released bend, dt = 1 ms")
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"))
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/studies"))
    args = parser.parse_args(argv)
    try:
        result = run_study()
    except ValueError as exc:
        print(f"timestep_study: {exc}", file=sys.stderr)
        return 2
    print_tables(result)
    text = json.dumps(result, indent=2)
    atomic_write(args.out / "timestep_study.json", lambda tmp: Path(tmp).write_text(text))
    plot(result, args.out / "timestep_study.png")
    print(f"wrote {args.out / 'timestep_study.json'} and {args.out / 'timestep_study.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

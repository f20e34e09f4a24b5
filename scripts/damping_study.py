"""Kelvin-Voigt damping study: the first bending mode of the hanging arm against tau.

Moved from the earlier ``timestep_study.py`` (whose time-step part is replaced by the
integrator, time-step and link-count study there).  For the Kelvin-Voigt retardation time
tau in {2.5, 5, 10, 20} ms at the default time step (1 ms) and chain:

- stability: ``timestep_study.stability``, 1 s from ``home`` with gravity on under every
  chamber at p_max, m1_chamber0 at p_max, and every module jammed at k_max; stable means no
  MuJoCo warning, finite state and simulated time that never resets (MuJoCo resets on bad
  qacc);
- released bend: settle with m1_chamber0 at 20 kPa (beta ~ 0.2 rad), release (ctrl
  0) and record the tip x; log decrement delta = ln(x_n / x_(n+1)) over successive
  maxima, zeta = delta / sqrt(4 pi^2 + delta^2), frequency from the peak spacing;
- linearisation: eigenvalues of ``mjd_transitionFD`` at rest, s = ln(lambda) / dt;
  the oscillatory mode of lowest frequency gives f1 and zeta1 (Kelvin-Voigt theory:
  zeta_n = omega_n tau / 2).

Usage: ``python scripts/damping_study.py [--out DIR]``. Writes ``damping_study.json``
and ``damping_study.png`` into ``--out`` (default ``results/studies/``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from timestep_study import stability  # noqa: E402  (scripts/, this file's folder)

from stiffflop_sim.atomic import atomic_write  # noqa: E402
from stiffflop_sim.model import generator as model  # noqa: E402
from stiffflop_sim.params import DEFAULT, RobotParams  # noqa: E402
from stiffflop_sim.physics.layout import ArmLayout  # noqa: E402

DAMPING_TIMES_MS = (2.5, 5.0, 10.0, 20.0)
RELEASE_PRESSURE = 20e3  # Pa
RELEASE_DURATION = 2.0  # s


def _pressures(layout: ArmLayout, entries: dict[tuple[int, int], float]) -> np.ndarray:
    grid = np.zeros((layout.n_modules, 3))
    for (module, chamber), pressure in entries.items():
        grid[module - 1, chamber] = pressure
    return layout.ctrl_from_pressures(grid)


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
    damping_rows = []
    for tau_ms in DAMPING_TIMES_MS:
        m = model.build_model(_params(material__damping_time=tau_ms * 1e-3))
        row = {"damping_time_ms": tau_ms, "stability": stability(m)}
        row["stable"] = all(row["stability"].values())
        row["released_bend"] = released_bend(m)
        row["linearised_first_mode"] = first_mode(m)
        omega = row["linearised_first_mode"].get("omega_n_rad_s")
        row["kelvin_voigt_zeta1"] = None if omega is None else omega * tau_ms * 1e-3 / 2.0
        damping_rows.append(row)
        print(f"  tau {tau_ms} ms done", file=sys.stderr)
    return {
        "segments_per_module": DEFAULT.sim.segments_per_module,
        "timestep_ms": 1e3 * DEFAULT.sim.timestep,
        "default_damping_time_ms": 1e3 * DEFAULT.material.damping_time,
        "mujoco_version": mujoco.__version__,
        "damping": damping_rows,
    }


def print_tables(result: dict) -> None:
    print(
        f"N = {result['segments_per_module']} links per module, dt = {result['timestep_ms']:g} ms"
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
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for row in result["damping"]:
        trace = row["released_bend"]["trace"]
        ax.plot(trace["t"], 1e3 * np.array(trace["x"]), label=f"tau {row['damping_time_ms']:g} ms")
    ax.set_xlabel("t after release (s)")
    ax.set_ylabel("tip x (mm)")
    ax.set_title(f"released bend, dt = {result['timestep_ms']:g} ms")
    ax.legend(fontsize=7)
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
        print(f"damping_study: {exc}", file=sys.stderr)
        return 2
    print_tables(result)
    text = json.dumps(result, indent=2)
    atomic_write(args.out / "damping_study.json", lambda tmp: Path(tmp).write_text(text))
    plot(result, args.out / "damping_study.png")
    print(f"wrote {args.out / 'damping_study.json'} and {args.out / 'damping_study.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

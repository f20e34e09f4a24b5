"""One primitive's entry of ``stiffflop primitives``' report.json (``primitive_report``).

- ``tip_path_mm``: the physics tip and the CC target's tip (kinematics of the feasible target)
  on the movement's time grid; ``tip_path_extent_mm``: their box, span and path length.
- ``cc_vs_physics``: the tip error |physics - CC target| over every recorded step (RMS, mean,
  p95, max, final) and per module the length (mm) and bending (rad; the vector
  [beta cos alpha, beta sin alpha], free of alpha's singularity at beta = 0) errors, the
  targets' ranges and when the module is bent most.
- ``retargeting_tip_difference_mm``: the DS-GMR continuum arm's tip vs the tip of its K-module
  CC retargeting (what the paper's CC approximation changes, before any physics).
- ``bend_speed_m_per_s``: the bend peak's speed on the reproduced surfaces
  (``stiffflop_learning.primitives.peak_speed``) and, on the physics, one module length over the
  time between the first and last modules' largest beta.
"""

from __future__ import annotations

import numpy as np

from stiffflop_learning import primitives as prim
from stiffflop_learning import surfaces
from stiffflop_sim.kinematics import cc as kinematics

__all__ = ["primitive_report"]

MIN_PEAK_BETA = 0.01  # rad: a module bent less than this has no bend passing to time


def _stats(values: np.ndarray) -> dict:
    values = np.asarray(values, dtype=float)
    return {
        "rms": float(np.sqrt(np.mean(values**2))),
        "mean": float(np.mean(values)),
        "p95": float(np.percentile(values, 95)),
        "max": float(np.max(values)),
        "final": float(values[-1]),
    }


def _bending(cc: np.ndarray) -> np.ndarray:
    """[beta cos alpha, beta sin alpha] (..., 2): alpha's singularity at beta = 0 removed."""
    return np.stack([cc[..., 2] * np.cos(cc[..., 1]), cc[..., 2] * np.sin(cc[..., 1])], -1)


def primitive_report(primitive, t: np.ndarray, target: dict, record, window) -> dict:
    """The report.json entry of one primitive played on the physics (module docstring):
    ``target`` from ``Player.target`` (x, offsets, cc, n_limited), ``record`` its run,
    ``window`` the bend-speed fit's (fractions of the movement)."""
    x, offsets, cc = target["x"], target["offsets"], target["cc"]
    times = primitive.arm.duration * t
    tip = np.stack([np.interp(times, record.time, record.tip[:, i]) for i in range(3)], -1)
    tip_target = np.stack(
        [np.interp(times, record.time, record.tip_target[:, i]) for i in range(3)], -1
    )
    arm_tip = surfaces.from_surfaces(x[..., :3], offsets)[:, -1]
    cc_tip = kinematics.tip_pose(cc)[0]
    error_mm = 1e3 * np.linalg.norm(record.tip - record.tip_target, axis=-1)
    span = 1e3 * (tip.max(axis=0) - tip.min(axis=0))
    summary = record.summary
    report = {
        "design": getattr(primitive, "design", None),
        "tip_path_mm": {
            "t_s": times.tolist(),
            "physics": (1e3 * tip).round(4).tolist(),
            "cc_target": (1e3 * tip_target).round(4).tolist(),
        },
        "tip_path_extent_mm": {
            "min": (1e3 * tip.min(axis=0)).tolist(),
            "max": (1e3 * tip.max(axis=0)).tolist(),
            "span": span.tolist(),
            "path_length": float(1e3 * np.linalg.norm(np.diff(tip, axis=0), axis=-1).sum()),
        },
        "cc_vs_physics": {"tip_error_mm": _stats(error_mm), "modules": _module_errors(record, cc)},
        "retargeting_tip_difference_mm": _stats(1e3 * np.linalg.norm(arm_tip - cc_tip, axis=-1)),
        "n_hard_limited": target["n_limited"],  # L, beta clipped to L0..1.8 L0, 2 pi / 3
        "n_clipped_targets": int(summary["n_clipped_targets"]),
        "projection_tip_shift_mm": float(summary["projection_tip_shift_mm"]),
        "length_growth_mm": _length_growth(x, cc),
        "stable": bool(summary["stable"]),
        "wall_time_s": float(summary["wall_time_s"]),
    }
    if np.abs(x[..., prim.THETA_X]).max() > 0:
        measured = prim.peak_speed(times, prim.bend_peak(x), window)
        report["bend_speed_m_per_s"] = {
            "measured_on_surfaces": measured,
            "window": list(window),
            # one module length between the instants modules 1 and K are bent most (physics)
            "between_module_peaks_physics": _module_peak_speed(report, primitive.arm.length),
        }
    return report


def _module_errors(record, cc: np.ndarray) -> list[dict]:
    """Per module: measured vs target length (mm) and bending (rad), and the targets' ranges."""
    out = []
    for k in range(cc.shape[1]):
        measured, wanted = record.cc_measured[:, k], record.cc_target[:, k]
        bending = np.linalg.norm(_bending(measured) - _bending(wanted), axis=-1)
        out.append(
            {
                "length_error_mm": _stats(1e3 * np.abs(measured[:, 0] - wanted[:, 0])),
                "bending_error_rad": _stats(bending),
                "target_length_mm": [
                    1e3 * float(cc[:, k, 0].min()),
                    1e3 * float(cc[:, k, 0].max()),
                ],
                "target_beta_rad": [float(cc[:, k, 2].min()), float(cc[:, k, 2].max())],
                # when the module is bent most: the bend's passage, target and physics
                "peak_beta_time_s": (
                    {
                        "target": float(record.time[np.argmax(wanted[:, 2])]),
                        "physics": float(record.time[np.argmax(measured[:, 2])]),
                    }
                    if wanted[:, 2].max() > MIN_PEAK_BETA
                    else None  # no bend passes: an argmax of noise would mean nothing
                ),
            }
        )
    return out


def _module_peak_speed(report: dict, arm_length: float) -> float | None:
    """Rest distance between the first and last modules' centres over the time between their
    largest physics beta (m/s); None for one module or no passage."""
    modules = report["cc_vs_physics"]["modules"]
    if len(modules) < 2:
        return None
    if modules[0]["peak_beta_time_s"] is None or modules[-1]["peak_beta_time_s"] is None:
        return None
    first, last = (m["peak_beta_time_s"]["physics"] for m in (modules[0], modules[-1]))
    if first == last:
        return None
    return arm_length * (len(modules) - 1) / len(modules) / (last - first)


def _length_growth(x: np.ndarray, cc: np.ndarray) -> dict:
    lengths = x[..., prim.DELTA_L]
    half = lengths.shape[1] // 2
    return {
        "arm_proximal_half": 1e3 * float(lengths[-1, :half].sum() - lengths[0, :half].sum()),
        "arm_distal_half": 1e3 * float(lengths[-1, half:].sum() - lengths[0, half:].sum()),
        "modules": (1e3 * (cc[-1, :, 0] - cc[0, :, 0])).tolist(),
    }

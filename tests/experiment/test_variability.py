"""Stiffness from the demonstration's variability: the schedule's properties, and the physics."""

from __future__ import annotations

import argparse
import types

import numpy as np
import pytest

from stiffflop_learning.experiment import ExperimentConfig
from stiffflop_learning.experiment.studies import variability
from stiffflop_learning.experiment.studies.variability import (
    DISTURBANCES,
    WINDOW_AFTER,
    schedules,
    tip_load,
)
from stiffflop_learning.experiment.task import demonstration
from stiffflop_learning.gmm import GMM
from stiffflop_learning.stiffness import module_variance, schedule_from_variance
from stiffflop_sim.params import DEFAULT

K_MAX = DEFAULT.jamming.k_max


def test_schedule_is_in_range_and_non_increasing_in_the_variance():
    variance = np.sort(np.random.default_rng(0).uniform(0.1, 2.0, size=500))
    v = schedule_from_variance(variance, K_MAX)
    assert np.all((v >= 0.0) & (v <= 1.0))
    assert np.all(np.diff(v) <= 0.0)
    assert v[0] == 1.0  # the most certain instant: full vacuum
    assert np.all(v[variance >= K_MAX * variance[0]] == 0.0)  # k_max times as uncertain: soft
    inside = variance < K_MAX * variance[0]  # k = k_max var_min / var in between
    k = 1.0 + (K_MAX - 1.0) * v[inside]
    assert np.allclose(k * variance[inside], K_MAX * variance[0], rtol=1e-12)


def test_schedule_refuses_bad_input():
    for variance, k_max in (([0.0, 1.0], 3.0), ([np.nan], 3.0), ([1.0], 1.0)):
        with pytest.raises(ValueError):
            schedule_from_variance(np.array(variance), k_max)


def test_one_gaussian_gives_its_schur_complement_everywhere():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(6, 6))
    cov = a @ a.T + np.eye(6)
    gmm = GMM.from_parameters(np.ones(1), rng.normal(size=(1, 6)), cov[None])
    variance = module_variance(gmm, np.linspace(0, 1, 7), np.linspace(0, 1, 9), 2)
    schur = cov[2:, 2:] - cov[2:, :2] @ np.linalg.solve(cov[:2, :2], cov[:2, 2:])
    assert np.allclose(variance, np.trace(schur) / 4, rtol=1e-12)


def test_the_module_whose_part_of_the_arm_varies_gets_the_softer_schedule():
    # two Gaussians split along s: the distal one (s > 0.5) has a 10x wider output
    means = np.array([[0.5, 0.25, 0.0, 0.0], [0.5, 0.75, 0.0, 0.0]])
    narrow, wide = np.diag([0.1, 0.005, 0.01, 0.01]), np.diag([0.1, 0.005, 0.1, 0.1])
    gmm = GMM.from_parameters(np.full(2, 0.5), means, np.stack([narrow, wide]))
    variance = module_variance(gmm, np.linspace(0, 1, 5), np.linspace(0, 1, 20), 2)
    v = schedule_from_variance(variance, K_MAX)
    assert np.all(variance[:, 1] > 5 * variance[:, 0])
    assert np.all(v[:, 0] > 0.9) and np.all(v[:, 1] == 0.0)


def test_the_demonstrations_schedule_is_stiff_only_where_its_variance_is_small():
    demo = demonstration(ExperimentConfig())
    plans, variance = schedules(demo, 2, K_MAX)
    v = plans["variability"]
    assert v.shape == (demo.t.size, 2) and np.all((v >= 0) & (v <= 1))
    order = np.argsort(variance.ravel())
    assert np.all(np.diff(v.ravel()[order]) <= 0.0)
    assert v.max() == 1.0 and v.min() == 0.0  # uses the whole range of the jamming


def test_a_jammed_arm_deflects_less_under_a_tip_pulse_than_a_soft_one():
    """Short physics: hold the demonstration's mid pose 0.6 s, push the tip 0.05 N along x for
    0.15 s; the deflection is against the same schedule unpushed."""
    from stiffflop_learning.experiment.rollouts.evaluators import experiment_arm, experiment_run

    config = ExperimentConfig()
    demo = demonstration(config)
    t = np.linspace(0.0, 1.0, 13)
    short = config.replace(motion_duration=0.6)
    times = short.motion_duration * t
    cc = np.repeat(demo.decoder.cc(demo.policy)[25:26], times.size, axis=0)
    arm = experiment_arm(short)
    load = tip_load(times, 0.2, 0.35, 0.05)
    deflection = {}
    for name, v in (("soft", 0.0), ("stiff", 1.0)):
        stiffness = np.full((times.size, 2), v)
        calm = experiment_run(arm, short, cc, t, stiffness=stiffness)
        pushed = experiment_run(arm, short, cc, t, stiffness=stiffness, tip_force=load)
        assert np.allclose(pushed.tip_force[pushed.time > 0.45], 0.0)
        assert np.all(pushed.stiffness == v)
        deflection[name] = np.linalg.norm(pushed.tip - calm.tip, axis=-1).max()
    assert deflection["soft"] > 1e-3  # the pulse moves the soft arm by more than a mm
    # measured 4.0 mm soft, 1.3 mm stiff (3.1x, closed loop); the open-loop static study finds
    # 2.35-2.82x at k_max (docs/physics.md, section 1); a jamming that did nothing gives 1x
    assert deflection["stiff"] < deflection["soft"] / 2.0


# ---- what report.json and the console say ------------------------------------------------
def _record(time, error_mm):
    """A record whose tip is ``error_mm`` (T,) off its target along x."""
    target = np.zeros((time.size, 3))
    tip = target + np.stack([1e-3 * error_mm, 0 * time, 0 * time], -1)
    return types.SimpleNamespace(time=time, tip=tip, tip_target=target)


def test_every_schedule_is_measured_in_each_disturbances_window_undisturbed_too():
    time = np.linspace(0.0, 2.01, 2011)
    # undisturbed: 1 mm, then 20 mm from 1.7 s (a jammed module that cannot follow)
    calm_error = np.where(time < 1.7, 1.0, 20.0)
    pushed = {label: _record(time, calm_error + 2.0) for label in DISTURBANCES}
    row = variability.tip_error_rows(_record(time, calm_error), pushed, 2.0)
    windows = variability.disturbance_windows(2.0)
    assert set(row["undisturbed"]["windows"]) == set(DISTURBANCES) == set(windows)
    movement = time <= 2.0
    assert row["undisturbed"]["rms_mm"] == pytest.approx(
        np.sqrt(np.mean(calm_error[movement] ** 2))
    )
    for label, (start, end) in DISTURBANCES.items():
        window = windows[label]
        stop = min((2.0 if end is None else end) + WINDOW_AFTER, 2.0)
        assert window[0] == start and window[1] == pytest.approx(stop)
        inside = (time >= window[0]) & (time <= window[1])
        calm_rms = np.sqrt(np.mean(calm_error[inside] ** 2))
        entry, calm = row[label], row["undisturbed"]["windows"][label]
        assert entry["window_s"] == calm["window_s"] == window
        assert calm["rms_mm"] == pytest.approx(calm_rms)
        assert entry["undisturbed_window_rms_mm"] == calm["rms_mm"]
        assert entry["window_rms_mm"] == pytest.approx(
            np.sqrt(np.mean((calm_error[inside] + 2) ** 2))
        )
        assert entry["deflection_max_mm"] == pytest.approx(2.0)


def _report(rows: dict) -> dict:
    """A report.json's fields the summary reads, for schedules with the given window RMS
    values: name -> (whole movement undisturbed, [(undisturbed, disturbed) per window])."""
    windows = {
        label: [start, min((2.0 if end is None else end) + WINDOW_AFTER, 2.0)]
        for label, (start, end) in DISTURBANCES.items()
    }
    results = {}
    for name, (whole, pairs) in rows.items():
        calm = {"rms_mm": whole, "windows": {}}
        row = {"undisturbed": calm}
        for (label, window), (before, after) in zip(windows.items(), pairs, strict=True):
            calm["windows"][label] = {"window_s": window, "rms_mm": before}
            row[label] = {"window_s": window, "window_rms_mm": after, "rms_mm": whole + after}
        results[name] = row
    return {"windows_s": windows, "disturbances_s": DISTURBANCES, "results": results}


def test_the_console_compares_each_window_with_the_same_window_undisturbed(monkeypatch, capsys):
    # the failing schedule: 9.9 mm over the whole movement, 1-2 mm in the early windows
    rows = {
        "variability": (9.9, [(1.1, 1.8), (1.0, 1.3), (15.0, 17.0), (12.0, 15.0)]),
        "soft": (0.35, [(0.2, 1.4), (0.25, 2.4), (0.3, 4.2), (0.3, 1.2)]),
    }
    report = _report(rows)
    monkeypatch.setattr(variability, "measure_variability", lambda *args, **kwargs: report)
    args = variability.add_arguments(argparse.ArgumentParser()).parse_args(["--out", "unused"])
    assert variability.main(args) == 0
    lines = capsys.readouterr().out.splitlines()
    windows = lines[1]
    for label, (start, stop) in report["windows_s"].items():
        assert f"{label} [{start:g}, {stop:g}]" in windows  # each window named with its span
    for name, (whole, pairs) in rows.items():
        (line,) = [line for line in lines if line.startswith(f"{name}: ")]
        for label, (before, after) in zip(report["windows_s"], pairs, strict=True):
            assert f"{label} {before:.2f} -> {after:.2f}" in line
        # the whole movement's RMS is there once, said to be that, not beside a window
        assert line.endswith(f"; whole movement, undisturbed {whole:.2f}")
        assert line.count(f"{whole:.2f}") == 1

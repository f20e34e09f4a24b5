"""Tip-error regression: the controller on the physics must not get worse.

Thresholds live in tests/probes/tip_error_thresholds.json (measured value + small margin).
"""

import json
import pathlib

import numpy as np
import pytest

from stiffflop_sim.control.controller import CCController
from stiffflop_sim.model import generator as model
from stiffflop_sim.probes import tip_errors as regression

THRESHOLDS = json.loads((pathlib.Path(__file__).with_name("tip_error_thresholds.json")).read_text())


@pytest.fixture(scope="module")
def setup():
    m = model.load_model()
    return m, CCController(m)


def test_static_targets_tip_error_under_threshold(setup):
    m, ctl = setup
    cfg = THRESHOLDS["static"]
    targets = regression.random_feasible_targets(ctl, cfg["n_targets"], seed=cfg["seed"])
    errors = regression.static_tip_errors(m, targets, hold=cfg["hold_s"], controller=ctl)
    print("static final tip errors (mm):", np.round(errors, 4).tolist())
    assert errors.max() <= cfg["max_final_mm"], errors
    assert np.median(errors) <= cfg["median_final_mm"], errors


def test_dynamic_sweep_tip_error_under_threshold(setup):
    m, ctl = setup
    cfg = THRESHOLDS["dynamic_sweep"]
    summary = regression.dynamic_tip_error(m, controller=ctl)
    print("sweep:", summary["tip_error_mm"], "clipped", summary["n_clipped_targets"])
    assert summary["tip_error_mm"]["rms"] <= cfg["rms_mm"]
    assert summary["tip_error_mm"]["max"] <= cfg["max_mm"]
    assert summary["n_clipped_targets"] <= cfg["max_clipped_targets"]


def test_random_feasible_targets_are_seeded(setup):
    _, ctl = setup
    a = regression.random_feasible_targets(ctl, 3, seed=7)
    b = regression.random_feasible_targets(ctl, 3, seed=7)
    c = regression.random_feasible_targets(ctl, 3, seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)

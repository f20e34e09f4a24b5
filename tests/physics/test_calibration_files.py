"""Calibration files: the committed one ships as package data; a corrupt one warns and is redone."""

import json
import re
import warnings

import numpy as np
import pytest

from stiffflop_sim.model import resources
from stiffflop_sim.model.generator import build_model
from stiffflop_sim.params import DEFAULT
from stiffflop_sim.physics import calibration_files
from stiffflop_sim.physics.layout import model_fingerprint


def test_committed_calibration_is_the_packaged_file_and_reads_without_warning():
    assert calibration_files.COMMITTED_CALIBRATION == resources.CALIBRATION_JSON
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cmap = calibration_files._read(calibration_files.COMMITTED_CALIBRATION, missing_ok=False)
    assert cmap is not None and len(cmap.fingerprint) == 64


@pytest.mark.parametrize(
    "content",
    ['{"fingerprint": "ab', '{"fingerprint": "abc"}', "[1, 2]", "7", "\udcff"],
    ids=["truncated", "missing-field", "a-list", "a-number", "not-utf8"],
)
def test_an_unreadable_file_warns_naming_it(tmp_path, content):
    path = tmp_path / "calibration.json"
    path.write_bytes(content.encode("utf-8", "surrogateescape"))
    with pytest.warns(UserWarning, match=re.escape(f"calibration file {path} is unreadable")):
        assert calibration_files._read(path, missing_ok=True) is None


def test_a_missing_file_is_silent_only_where_allowed(tmp_path):
    path = tmp_path / "absent.json"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert calibration_files._read(path, missing_ok=True) is None
    with pytest.warns(UserWarning, match=re.escape(f"calibration file {path} does not exist")):
        assert calibration_files._read(path, missing_ok=False) is None


def test_a_corrupt_cached_calibration_warns_and_is_identified_again(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    # another timestep: a model whose fingerprint is not the committed one, so it is cached
    model = build_model(DEFAULT.replace(sim__timestep=0.0008))
    fingerprint = model_fingerprint(model)
    cached = tmp_path / "stiffflop" / f"calibration-{fingerprint[:16]}.json"
    cached.parent.mkdir()
    cached.write_text('{"fingerprint": "' + fingerprint[:20])  # a write cut short
    with pytest.warns(UserWarning, match=re.escape(f"calibration file {cached} is unreadable")):
        cmap = calibration_files.load_or_identify(model)
    assert cmap.fingerprint == fingerprint
    assert json.loads(cached.read_text())["fingerprint"] == fingerprint  # re-cached
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the rewritten cache reads cleanly
        again = calibration_files.load_or_identify(model)
    np.testing.assert_array_equal(again.bend_stiffness, cmap.bend_stiffness)

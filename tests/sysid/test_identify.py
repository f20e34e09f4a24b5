"""stiffflop identify: known perturbations recovered from synthetic measurements (0.05 mm
noise), and malformed measurements refused in one line (exit 2).  Short horizons (0.8 s)."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from stiffflop_sim import cli
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.params import DEFAULT
from stiffflop_sim.sysid import data, example, fit

pytest.importorskip("tabulate", reason="mujoco.sysid's optional deps: the sysid extra")

DURATION = 0.8


def synthetic(truth, jammed, seed=0):
    return example.measured(truth, example.example_inputs(truth, DURATION, jammed), seed=seed)


def assert_recovered(result, truth, keys):
    for key in keys:
        group, name = key.split(".")
        true = getattr(getattr(truth, group), name)
        entry = result.values[key]
        assert abs(entry["value"] - true) <= 0.05 * true, (key, entry, true)
        assert entry["low"] <= true <= entry["high"], (key, entry, true)


@pytest.mark.parametrize(
    ("scale", "tau"), [(1.3, 0.02), (0.7, 0.08)], ids=["E+30%,tau20ms", "E-30%,tau80ms"]
)
def test_modulus_and_lag_recovered(scale, tau):
    truth = DEFAULT.replace(
        material__youngs_modulus=scale * DEFAULT.material.youngs_modulus, pneumatic__tau=tau
    )
    experiments = synthetic(truth, jammed=False)
    keys = fit.default_keys(experiments)
    assert "jamming.k_max" not in keys
    result = fit.fit(DEFAULT, experiments, keys, workers=2)
    assert_recovered(result, truth, ("material.youngs_modulus", "pneumatic.tau"))
    assert result.rms_after < 0.06 < result.rms_before  # mm: down to the noise


@pytest.mark.parametrize("k_max", [1.5, 3.0])
def test_jamming_ratio_recovered(k_max):
    truth = DEFAULT.replace(
        material__youngs_modulus=1.2 * DEFAULT.material.youngs_modulus,
        pneumatic__tau=0.05,
        jamming__k_max=k_max,
    )
    start = DEFAULT.replace(jamming__k_max=2.2)
    experiments = synthetic(truth, jammed=True, seed=1)
    keys = ("material.youngs_modulus", "pneumatic.tau", "jamming.k_max")
    result = fit.fit(start, experiments, keys, workers=2)
    assert_recovered(result, truth, keys)


def test_a_wrong_setup_fails_the_check():
    """The check can fail: fitted without the lag, a 50 ms lag is absorbed elsewhere."""
    truth = DEFAULT.replace(pneumatic__tau=0.05)
    experiments = synthetic(truth, jammed=False)
    result = fit.fit(DEFAULT, experiments, ("material.youngs_modulus",), workers=1)
    assert result.rms_after > 0.2  # mm: far above the noise, no good fit
    with pytest.raises(AssertionError):
        assert_recovered(
            result, truth.replace(material__youngs_modulus=1.3 * 90e3), ("material.youngs_modulus",)
        )


def test_rollout_is_deterministic_for_any_worker_count():
    exps = example.example_inputs(DEFAULT, 0.3, jammed=True)
    keys = fit.default_keys(exps)
    points = np.array([[90.0, 10.0, 20.0, 3.0, 2.0], [95.0, 12.0, 30.0, 0.0, 2.5]])
    one = fit._Rollouts(DEFAULT, keys, exps, 1)
    two = fit._Rollouts(DEFAULT, keys, exps, 2)
    try:
        for a, b in zip(one.tips(points), two.tips(points), strict=True):
            for x, y in zip(a, b, strict=True):
                np.testing.assert_array_equal(x, y)
    finally:
        one.close(), two.close()


def test_command_end_to_end(tmp_path):
    folder, out = tmp_path / "example", tmp_path / "out"
    assert cli.main(["identify", "--make-example", str(folder)]) == 0
    # a shorter fit: the example's files cut to 0.6 s
    for path in folder.glob("*.csv"):
        lines = path.read_text().splitlines()
        path.write_text("\n".join(lines[:61]) + "\n")
    argv = ["identify", "--data", str(folder), "--out", str(out), "--workers", "2"]
    argv += ["--fit", "material.youngs_modulus,pneumatic.tau"]
    assert cli.main(argv) == 0
    blob = json.loads((out / "identification.json").read_text())
    assert set(blob["material.youngs_modulus"]) >= {"value", "low", "high"}
    assert blob["residual_rms_mm"]["after"] < blob["residual_rms_mm"]["before"]
    assert (out / "tip_paths.png").stat().st_size > 10_000
    from stiffflop_sim.robot_file import read_robot_file

    fitted = read_robot_file(out / "identified.toml")
    assert fitted.material.youngs_modulus == pytest.approx(blob["material.youngs_modulus"]["value"])
    assert cli.main(argv) == 2  # refuses to overwrite without --force


# ---- malformed measurements -----------------------------------------------------------------
def one_line(capsys, argv) -> str:
    code = cli.main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("stiffflop: error: "), err
    return err


@pytest.fixture
def good_csv(tmp_path):
    exp = example.example_inputs(DEFAULT, 0.1, jammed=False)[0]
    folder = tmp_path / "data"
    folder.mkdir()
    data.write_experiment(folder / "run.csv", exp)
    return folder / "run.csv"


def edit(path, change):
    lines = path.read_text().splitlines()
    header, rows = lines[0].split(","), [line.split(",") for line in lines[1:]]
    change(header, rows)
    path.write_text("\n".join(",".join(r) for r in [header, *rows]) + "\n")


def set_cell(column, row, value):
    def change(header, rows):
        rows[row][header.index(column)] = value

    return change


def drop(column):
    def change(header, rows):
        i = header.index(column)
        del header[i]
        for r in rows:
            del r[i]

    return change


def rename(old, new):
    def change(header, rows):
        header[header.index(old)] = new

    return change


@pytest.mark.parametrize(
    ("change", "said"),
    [
        (set_cell("tip_x", 3, "nan"), "row 5, column 'tip_x': 'nan'; must be a finite number"),
        (drop("p_2_1"), "missing column(s) p_2_1"),
        (drop("tip_z"), "missing column(s) tip_z"),
        (rename("p_2_1", "p_3_1"), "names module 3; this arm has modules 1..2"),
        (set_cell("t", 4, "0.0"), "t must be strictly increasing"),
        (set_cell("p_1_0", 2, "250000"), "allowed [0, 200000] Pa"),
        (rename("p_2_1", "pressure"), "unknown; allowed: t, p_i_k"),
    ],
    ids=[
        "nan",
        "missing-pressure",
        "missing-tip",
        "unknown-module",
        "t-back",
        "p-range",
        "unknown",
    ],
)
def test_bad_measurements_end_in_one_line(capsys, tmp_path, good_csv, change, said):
    edit(good_csv, change)
    err = one_line(
        capsys, ["identify", "--data", str(good_csv.parent), "--out", str(tmp_path / "o")]
    )
    assert str(good_csv) in err and said in err, err
    assert not (tmp_path / "o").exists()


def test_unknown_fit_key_lists_the_allowed(capsys, tmp_path, good_csv):
    argv = ["identify", "--data", str(good_csv.parent), "--out", str(tmp_path / "o")]
    err = one_line(capsys, [*argv, "--fit", "material.youngs_modulus,mass"])
    assert "'mass'" in err and "allowed: material.youngs_modulus" in err
    err = one_line(capsys, [*argv, "--fit", "jamming.k_max"])
    assert "needs an experiment that jams" in err


def test_without_the_sysid_extra_the_command_says_how_to_install_it(monkeypatch, tmp_path):
    """mujoco.sysid imports without its optional dependencies, as an empty package."""
    import types

    import mujoco

    from stiffflop_sim.sysid import fit as fit_module

    empty = types.ModuleType("mujoco.sysid")
    monkeypatch.setattr(mujoco, "sysid", empty, raising=False)
    monkeypatch.setitem(sys.modules, "mujoco.sysid", empty)
    with pytest.raises(UserInputError, match=r"pip install 'stiffflop-sim\[sysid\]'"):
        fit_module.fit(DEFAULT, [], ("pneumatic.tau",))

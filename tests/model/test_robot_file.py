"""The robot description file (``stiffflop_sim.robot_file``): what a file names is what the arm
gets, in SI or with a stated unit; anything else is one line naming the key and the value."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stiffflop_sim.errors import UserInputError
from stiffflop_sim.params import DEFAULT, describe
from stiffflop_sim.robot_file import GROUPS, read_robot_file, robot_params, write_robot_file


def test_an_empty_file_is_the_default_arm(tmp_path):
    path = tmp_path / "arm.toml"
    path.write_text("# nothing changed\n")
    assert read_robot_file(path) == DEFAULT


def test_values_in_si_and_with_units_are_the_same_arm(tmp_path):
    si = tmp_path / "si.toml"
    si.write_text(
        "[material]\nyoungs_modulus = 150000.0\ndamping_time = 0.012\n"
        "[pneumatic]\ntau = 0.057\n[module]\nmax_beta = 1.5707963267948966\n"
    )
    units = tmp_path / "units.toml"
    units.write_text(
        '[material]\nyoungs_modulus = "150 kPa"\ndamping_time = "12 ms"\n'
        '[pneumatic]\ntau = "57 ms"\n[module]\nmax_beta = "90 deg"\n'
    )
    a, b = read_robot_file(si), read_robot_file(units)
    assert a.material.youngs_modulus == 150e3 and a.pneumatic.tau == 0.057
    assert a.material == b.material and a.pneumatic == b.pneumatic
    assert math.isclose(b.module.max_beta, math.pi / 2, rel_tol=1e-15)
    assert a.module.rest_length == DEFAULT.module.rest_length  # untouched keys: the default's


def test_the_module_count_carries_the_length_dependent_defaults(tmp_path):
    path = tmp_path / "arm.toml"
    path.write_text("n_modules = 3\n")
    assert read_robot_file(path) == DEFAULT.with_modules(3)
    path.write_text("n_modules = 3\n[tissue]\nsurface_depth = 0.2\n")
    assert read_robot_file(path).tissue.surface_depth == 0.2  # unless the file gives them


def test_every_key_of_describe_can_be_set_and_round_trips(tmp_path):
    keys = [k for k in describe(DEFAULT) if k != "derived" and "." in k]
    assert {k.split(".")[0] for k in keys} == set(GROUPS)
    path = tmp_path / "resolved.toml"
    arm = DEFAULT.replace(material__youngs_modulus=123456.7, pneumatic__tau=0.0401)
    write_robot_file(arm, path, header="a test")
    assert read_robot_file(path) == arm
    text = path.read_text()
    assert all(f"\n{k.split('.')[1]} = " in text for k in keys)  # every value written
    assert "youngs_modulus = 123456.7  # Pa\n" in text and "(default)" in text


@settings(max_examples=40, deadline=None)
@given(
    modulus=st.floats(1e3, 1e7, allow_nan=False),
    tau=st.floats(0.0, 1.0, allow_nan=False),
    k_max=st.floats(1.0, 20.0, allow_nan=False),
)
def test_a_written_file_reads_back_to_the_same_parameters(tmp_path_factory, modulus, tau, k_max):
    arm = DEFAULT.replace(
        material__youngs_modulus=modulus, pneumatic__tau=tau, jamming__k_max=k_max
    )
    path = tmp_path_factory.mktemp("arm") / "arm.toml"
    write_robot_file(arm, path)
    assert read_robot_file(path) == arm


@pytest.mark.parametrize(
    "text, needle",
    [
        ("[material]\nyoungs = 1.0\n", "unknown key 'material.youngs'; [material] has: "),
        ("[materials]\nyoungs_modulus = 1.0\n", "unknown key 'materials'"),
        ("colour = 1\n", "unknown key 'colour'"),
        ("material = 3\n", "material = 3; must be a table [material]"),
        ('[material]\nyoungs_modulus = "150 kN"\n', "give a number in Pa, or text with a unit"),
        ('[material]\nyoungs_modulus = "fast"\n', "'fast'; give a number in Pa"),
        ("[material]\nyoungs_modulus = true\n", "must be a number, not true/false"),
        ("[material]\nyoungs_modulus = -5.0\n", "youngs_modulus=-5.0 Pa must be > 0"),
        ("[material]\nyoungs_modulus = nan\n", "must be finite"),
        ("[pneumatic]\ntau = -0.01\n", "pneumatic tau=-0.01 s; must be finite and >= 0"),
        ("[sim]\nsegments_per_module = 12.5\n", "must be an integer, e.g. 12"),
        ("[sim]\nintegrator = 4\n", "must be text, e.g. 'implicitfast'"),
        ('[sim]\nintegrator = "leapfrog"\n', "integrator='leapfrog'; allowed: euler"),
        ('[jamming]\nk_max = "3 Pa"\n', "give a number in no unit"),
        ("n_modules = 0\n", "n_modules = 0; must be an integer >= 1"),
        ("n_modules = 2.0\n", "n_modules = 2.0; must be an integer >= 1"),
        ("[material\n", "is not valid TOML"),
    ],
)
def test_a_bad_file_is_one_line_naming_the_key(tmp_path, text, needle):
    path = tmp_path / "arm.toml"
    path.write_text(text)
    with pytest.raises(UserInputError) as caught:
        read_robot_file(path)
    message = str(caught.value)
    assert needle in message and "\n" not in message
    assert str(path) in message


def test_a_missing_or_binary_file_is_one_line(tmp_path):
    with pytest.raises(UserInputError, match="does not exist"):
        read_robot_file(tmp_path / "none.toml")
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(UserInputError, match="is not UTF-8 text"):
        read_robot_file(binary)


def test_a_parsed_table_is_checked_the_same_way():
    assert robot_params({"pneumatic": {"tau": 0.02}}).pneumatic.tau == 0.02
    assert robot_params({"pneumatic": {"delay": "5 ms"}}).pneumatic.delay == 0.005
    with pytest.raises(UserInputError, match="^mine: unknown key 'pneumatic.dead_time'"):
        robot_params({"pneumatic": {"dead_time": 0.02}}, "mine")
    with pytest.raises(UserInputError, match="delay=-0.01 s; must lie in"):
        robot_params({"pneumatic": {"delay": -0.01}}, "mine")

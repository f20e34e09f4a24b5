"""scripts/elastica_check.py: the Cosserat rod on one small case, and its refusal without the
extra.  The rod test runs only where PyElastica is installed (the ``elastica`` extra)."""

import math
import sys

import numpy as np
import pytest

from stiffflop_sim.cli.options import load_scene
from stiffflop_sim.params import DEFAULT

ELEMENTS = 20  # few elements: the closed forms hold for any count (docs/elastica.md)


def test_refuses_with_one_line_naming_the_extra(monkeypatch, capsys, load_script):
    check = load_script("elastica_check")
    monkeypatch.setitem(sys.modules, "elastica", None)  # import elastica raises ImportError
    with pytest.raises(SystemExit) as exit_info:
        check.main([])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "[elastica]" in err


def test_one_chamber_at_a_quarter_p_max_matches_the_chain_and_both_closed_forms(load_script):
    ea = pytest.importorskip("elastica")
    check = load_script("elastica_check")
    pressures = np.array([0.25 * DEFAULT.module.max_pressure, 0.0, 0.0])
    want = check.analytic(pressures, ELEMENTS)
    model, _ = load_scene(None)
    chain = check.chain_response(model, pressures)
    rod = check.solve_rod(ea, pressures, ELEMENTS)
    assert rod["settled"] and rod["largest_shear_strain"] < 1e-9
    # the chain against its closed form: measured 2.2e-7 (bend) and 1.2e-5 (elongation) relative
    assert chain["bend_deg"] == pytest.approx(want["chain_bend_deg"], rel=1e-6)
    assert chain["elongation"] == pytest.approx(want["chain_elongation"], rel=5e-5)
    # the rod against its closed form, e = 1 / (1 - F / (E A_m)), beta e^3 (1 - 1/n): measured
    # 3e-12 relative; 1e-6 leaves the settle criterion's residual motion (1e-9 m/s) room
    assert rod["elongation"] == pytest.approx(want["cosserat_elongation"], rel=1e-6)
    assert rod["bend_deg"] == pytest.approx(want["cosserat_bend_deg_discrete"], rel=1e-6)
    # so the rod bends the chain's bend times the stretch's cube: 1.2299 at 0.25 p_max
    stretch = 1.0 + want["cosserat_elongation"]
    factor = stretch**3 * (1.0 - 1.0 / ELEMENTS)
    assert rod["bend_deg"] / chain["bend_deg"] == pytest.approx(factor, rel=1e-6)
    assert math.isclose(rod["tip_tangent_angle_deg"], rod["bend_deg"], rel_tol=1e-9)

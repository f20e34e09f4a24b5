"""Controller: closed-form chamber map, calibration, feasibility clipping."""

import numpy as np
import pytest

from stiffflop_sim import errors
from stiffflop_sim.control.controller import CCController
from stiffflop_sim.control.feasibility_box import box_lstsq
from stiffflop_sim.control.gains import ControllerGains
from stiffflop_sim.errors import InfeasibleTargetError
from stiffflop_sim.kinematics import cc as kinematics
from stiffflop_sim.physics import calibration, calibration_files
from stiffflop_sim.physics import identify as identify_module
from stiffflop_sim.physics.layout import model_fingerprint


def test_chamber_map_produces_the_requested_force_and_moment(controller):
    cmap = controller.map
    cc = np.array([[0.07, 0.4, 0.9], [0.068, -2.0, 0.5]])
    p = cmap.pressures(kinematics.bending_vector(cc))
    area, d, theta = cmap.chamber_area, cmap.chamber_offset, cmap.chamber_angle
    force = (area * p).sum(-1)
    moment = np.stack(
        [(area * d * p * np.cos(theta)).sum(-1), (area * d * p * np.sin(theta)).sum(-1)], -1
    )
    np.testing.assert_allclose(force, cmap.axial_stiffness * (cc[:, 0] - cmap.rest_length))
    beta = cc[:, 2]
    m_expected = cmap.bend_stiffness * beta + cmap.bend_stiffness3 * beta**3
    # the moment points away from the bending direction: the inflated side lengthens
    direction = np.stack([np.cos(cc[:, 1]), np.sin(cc[:, 1])], -1)
    # (chamber sites are rounded to 6 digits in the XML, hence rtol 1e-6)
    np.testing.assert_allclose(moment, -m_expected[:, None] * direction, rtol=1e-6)


def test_identified_stiffness_matches_beam_theory(controller):
    from stiffflop_sim.params import DEFAULT

    cmap = controller.map
    np.testing.assert_allclose(cmap.axial_stiffness, DEFAULT.axial_stiffness, rtol=0.01)
    np.testing.assert_allclose(cmap.bend_stiffness, DEFAULT.bending_stiffness, rtol=0.03)
    # link offsets are stored to 6 significant digits in the XML (l = L0/12)
    np.testing.assert_allclose(cmap.rest_length, DEFAULT.module.rest_length, rtol=2e-6)


def test_committed_calibration_is_current(scene):
    committed = calibration.ChamberMap.from_json(
        __import__("json").loads(calibration_files.COMMITTED_CALIBRATION.read_text())
    )
    assert committed.fingerprint == model_fingerprint(scene), (
        "models/stiffflop/calibration.json is stale: run 'stiffflop calibrate --write'"
    )
    fresh = identify_module.identify(scene)
    for name in ("axial_stiffness", "bend_stiffness", "bend_stiffness3", "rest_length"):
        np.testing.assert_allclose(getattr(fresh, name), getattr(committed, name), rtol=1e-6)


def test_load_or_identify_uses_the_committed_file_without_simulating(scene, monkeypatch):
    def fail(*_args, **_kwargs):
        raise AssertionError("identify() must not run when the committed calibration matches")

    monkeypatch.setattr(identify_module, "identify", fail)
    cmap = calibration_files.load_or_identify(scene)
    assert cmap.fingerprint == model_fingerprint(scene)


INFEASIBLE_CC = np.array(
    [
        [[0.052, 0.0, 0.8], [0.06, 0.0, 0.2]],  # beta=0.8 at L=1.04 L0: needs negative pressure
        [[0.12, 0.0, 0.2], [0.06, 0.0, 3.0]],  # L > 1.8 L0 and beta > 2 pi/3
        [[0.07, 0.3, 0.4], [0.07, 0.3, 0.4]],  # feasible
    ]
)


@pytest.fixture(scope="module")
def module_controller(scene):
    return CCController(scene, feasibility="module")


def _assert_feasible(ctl, feasible):
    rest = ctl.map.rest_length[:, None]
    assert np.all(feasible[..., 0] >= rest.T - 1e-12)
    assert np.all(feasible[..., 0] <= 1.8 * rest.T + 1e-12)
    assert np.all(feasible[..., 2] <= 2 * np.pi / 3 + 1e-12)
    assert np.all(feasible[..., 2] <= ctl.map.max_bend * (1 - ctl.gains.pressure_margin) + 1e-12)
    lo, hi = ctl.limits.lo, ctl.limits.hi
    for row in feasible:
        p = ctl.map.pressures(kinematics.bending_vector(row)) + ctl.gravity_pressures(row)
        assert np.all(p >= lo - 1e-6) and np.all(p <= hi + 1e-6)


@pytest.mark.parametrize("mode", ["tip", "module"])
def test_infeasible_targets_are_made_feasible_and_counted(
    scene, controller, module_controller, mode
):
    ctl = controller if mode == "tip" else module_controller
    assert ctl.feasibility == mode
    feasible, n = ctl.make_feasible(INFEASIBLE_CC)
    np.testing.assert_allclose(feasible[2], INFEASIBLE_CC[2])  # a feasible target is kept
    _assert_feasible(ctl, feasible)
    moved = np.any(np.abs(feasible - INFEASIBLE_CC) > 1e-12, axis=-1)
    assert n == moved.sum()
    # per module, only the offending modules move; jointly, the first row's second one too
    assert moved.tolist() == [[True, mode == "tip"], [True, True], [False, False]]


def test_the_tip_projection_keeps_the_tip_nearer_than_the_module_projection(
    controller, module_controller
):
    wanted = kinematics.tip_pose(INFEASIBLE_CC[:2])[0]
    by_tip = kinematics.tip_pose(controller.make_feasible(INFEASIBLE_CC[:2])[0])[0]
    by_module = kinematics.tip_pose(module_controller.make_feasible(INFEASIBLE_CC[:2])[0])[0]
    err_tip = np.linalg.norm(by_tip - wanted, axis=-1)
    err_module = np.linalg.norm(by_module - wanted, axis=-1)
    assert np.all(err_module > 2 * err_tip)  # measured: 15.4 / 15.5 mm against 7.2 / 0.03 mm
    # the second row's tip is reachable (a feasible pose within 0.05 mm proves it); the joint
    # projection keeps it, the per-module one moves it by 15 mm
    assert err_tip[1] < 5e-5


def test_an_overshooting_tip_projection_keeps_its_best_feasible_iterate(
    controller, module_controller
):
    # random knot (seed 0, trial 222 of a uniform draw in the workspace) whose last
    # Gauss-Newton step leaves the pressure band
    cc = np.array([[[0.075, -0.6984, 1.9624], [0.0721, 1.4661, 0.8301]]])
    clipped = controller.limits.clip(cc)
    best, converged = controller.projector._keep_tip(cc, clipped, clipped)
    assert not converged[0] and np.isfinite(best[0]).all()
    by_tip = controller.make_feasible(cc)[0]
    np.testing.assert_array_equal(by_tip[0], best[0])  # nearer than the per-module answer
    _assert_feasible(controller, by_tip)
    by_module = module_controller.make_feasible(cc)[0]
    wanted = kinematics.tip_pose(cc[0])[0]
    err_tip = np.linalg.norm(kinematics.tip_pose(by_tip[0])[0] - wanted)
    err_module = np.linalg.norm(kinematics.tip_pose(by_module[0])[0] - wanted)
    assert err_tip < 0.75 * err_module  # measured 34.4 mm against 67.9 mm


def test_after_a_jump_the_tip_projection_starts_afresh(controller):
    # two infeasible knots far apart: the second is projected as if it came alone
    first = INFEASIBLE_CC[1]
    second = np.array([[0.0684, 2.5525, 1.763], [0.0807, -0.6714, 1.3247]])
    both = controller.make_feasible(np.stack([first, second]))[0]
    np.testing.assert_array_equal(both[1], controller.make_feasible(second[None])[0][0])


def test_a_failed_tip_projection_falls_back_to_the_module_one(scene, module_controller):
    def no_feasible_iterate(target, clipped, start, start_pressures=None):
        return np.full_like(clipped, np.nan), np.zeros(len(clipped), dtype=bool)

    # a controller of its own: it keeps its last answer (CCController.make_feasible), so the
    # shared one would hand this fallback to the tests after it, whatever order they run in
    controller = CCController(scene)
    controller.projector._keep_tip = no_feasible_iterate
    np.testing.assert_array_equal(
        controller.make_feasible(INFEASIBLE_CC)[0],
        module_controller.make_feasible(INFEASIBLE_CC)[0],
    )


def test_only_moved_modules_count_however_their_angles_are_written(module_controller):
    # the second module is feasible; alpha + 2 pi (and any alpha at beta = 0) is the same target
    for second in ([0.06, 0.3 + 2 * np.pi, 0.2], [0.06, 1.0, 0.0]):
        cc = np.array([[[0.052, 0.0, 0.8], second]])
        assert module_controller.make_feasible(cc)[1] == 1


def test_unknown_feasibility_mode_is_a_clear_error(scene):
    with pytest.raises(errors.UserInputError, match=r"feasibility='nearest'.*'tip', 'module'"):
        CCController(scene, feasibility="nearest")


def test_strict_mode_raises_on_infeasible_target(scene):
    ctl = CCController(scene, strict=True)
    with pytest.raises(InfeasibleTargetError, match=r"cc\[0, 0\].*kPa"):
        ctl.make_feasible(np.array([[[0.052, 0.0, 0.8], [0.06, 0.0, 0.2]]]))
    with pytest.raises(ValueError, match="beta"):
        ctl.make_feasible(np.array([[[0.07, 0.0, 2.5], [0.07, 0.0, 0.2]]]))


@pytest.mark.parametrize(
    "field,value",
    [("ki", -1.0), ("kp", float("nan")), ("control_period", 0.0), ("pressure_margin", 0.6)],
)
def test_bad_gains_are_rejected(field, value):
    with pytest.raises(errors.UserInputError, match=field):
        ControllerGains(**{field: value}).validate()


def test_prepare_rejects_bad_trajectories(controller):
    cc = np.tile([0.07, 0.0, 0.5], (3, 2, 1))
    with pytest.raises(errors.UserInputError, match="shape"):
        controller.prepare(np.arange(3.0), cc[:, :1])
    with pytest.raises(errors.UserInputError, match=r"increasing; t\[1\] = 1.0 s, t\[2\] = 1.0 s"):
        controller.prepare(np.array([0.0, 1.0, 1.0]), cc)
    with pytest.raises(errors.UserInputError, match="finite"):
        controller.prepare(np.array([0.0, np.nan, 2.0]), cc)
    with pytest.raises(errors.UserInputError, match="duration"):
        controller.prepare(np.arange(3.0), cc, duration=-1.0)


def test_infeasible_target_error_is_the_user_input_error_of_errors_py():
    assert InfeasibleTargetError is errors.InfeasibleTargetError
    assert issubclass(InfeasibleTargetError, errors.UserInputError)


def test_default_limits_come_from_the_robot_parameters(controller):
    from stiffflop_sim.params import DEFAULT

    assert controller.max_elongation == DEFAULT.module.max_elongation
    assert controller.max_beta == DEFAULT.module.max_beta
    np.testing.assert_allclose(
        controller.limits.bend_cap,
        np.minimum(DEFAULT.module.max_beta, controller.map.max_bend * 0.95),  # 5 % margin
    )


@pytest.mark.parametrize("shape", [(3, 3), (12, 6), (9, 6)])
def test_box_least_squares_matches_a_reference_solver(shape):
    """The exact BVLS of the projections against scipy's lsq_linear, many bounds active."""
    from scipy.optimize import lsq_linear

    rng = np.random.default_rng(11)
    n_active = []
    for _ in range(200):
        a_mat = rng.normal(size=shape) + 2.0 * np.eye(*shape)
        b_vec = 3.0 * rng.normal(size=shape[0])
        lo, hi = -rng.random(shape[1]), rng.random(shape[1])
        x = box_lstsq(a_mat, b_vec, lo, hi)
        ref = lsq_linear(a_mat, b_vec, bounds=(lo, hi), method="bvls", tol=1e-14).x
        assert np.all(x >= lo) and np.all(x <= hi)
        np.testing.assert_allclose(x, ref, atol=1e-10)
        n_active.append(int(np.sum((x == lo) | (x == hi))))
    counts = np.bincount(n_active, minlength=shape[1] + 1)
    assert counts[0] < 20 and counts[2:].sum() > 100  # most draws have several bounds active


def test_box_least_squares_returns_the_unconstrained_solution_inside_the_box():
    a_mat = np.array([[2.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    b_vec = np.array([1.0, 0.5, 1.0])
    inside = box_lstsq(a_mat, b_vec, np.full(2, -10.0), np.full(2, 10.0))
    np.testing.assert_allclose(inside, np.linalg.lstsq(a_mat, b_vec, rcond=None)[0])


def test_a_module_view_of_the_chamber_map_matches_the_full_map(controller):
    cmap = controller.map
    bending = kinematics.bending_vector(np.array([[0.07, 0.4, 0.9], [0.068, -2.0, 0.5]]))
    full_p, full_jac = cmap.pressures(bending), cmap.pressure_jacobian(bending)
    for i in range(bending.shape[0]):
        one = cmap.module(i)
        assert one.rest_length.shape == (1,) and one.chamber_area.shape == (1, 3)
        np.testing.assert_array_equal(one.pressures(bending[i : i + 1])[0], full_p[i])
        np.testing.assert_array_equal(one.pressure_jacobian(bending[i : i + 1])[0], full_jac[i])
    with pytest.raises(IndexError, match="modules 0 .. 1"):
        cmap.module(2)

"""The reference's fast paths against straightforward implementations.

``reference.prepare`` fits and samples the PCHIP interpolant itself, inverts 3x3 blocks by the
adjugate and forms the damped tip pseudo-inverse from H = J G^-1; ``kinematics.chain`` gives the
tip and its Jacobian in bending-vector form.  Each is checked here against the plain way: scipy's
``PchipInterpolator``, ``np.linalg.inv``, the pseudo-inverse as its formula is written, the chain
as a per-sample loop of matrix products, and central differences.
"""

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from stiffflop_sim.control import reference
from stiffflop_sim.kinematics import cc as kinematics
from stiffflop_sim.kinematics import chain as kinematics_chain


def random_cc(rng, shape, max_beta=2.0):
    length = rng.uniform(0.05, 0.09, shape)
    alpha = rng.uniform(-np.pi, np.pi, shape)
    beta = rng.uniform(0.0, max_beta, shape)
    beta.flat[::5] = rng.uniform(0.0, 0.15, beta.flat[::5].shape)  # the series branch
    beta.flat[::11] = 0.0  # straight modules
    return np.stack([length, alpha, beta], axis=-1)


# ---------------------------------------------------------------------------- PCHIP


def knot_values(rng, n):
    y = rng.standard_normal((n, 2, 3))
    if n > 3:
        y[2] = y[1]  # a hold: flat between equal knots
        y[-1, 0, 0] = y[-2, 0, 0]
    return y


@pytest.mark.parametrize("n_knots", [2, 3, 4, 9, 51])
def test_pchip_is_scipys_to_the_bit(n_knots):
    rng = np.random.default_rng(n_knots)
    x = np.cumsum(rng.uniform(0.01, 0.2, n_knots)) - 0.01
    x -= x[0]
    y = knot_values(rng, n_knots)
    plain = PchipInterpolator(x, y, axis=0, extrapolate=False)
    c = reference.pchip_coefficients(x, y)
    np.testing.assert_array_equal(c, plain.c)
    t = np.concatenate([np.linspace(0.0, x[-1], 333), x])  # the knots themselves included
    by_interval_last = np.moveaxis(c, 1, -1)
    values, rate = reference.pchip_values(by_interval_last, x, t, rate=True)
    np.testing.assert_array_equal(np.moveaxis(values, -1, 0), plain(t))
    np.testing.assert_array_equal(np.moveaxis(rate, -1, 0), plain.derivative()(t))
    np.testing.assert_array_equal(reference.pchip_values(by_interval_last, x, t), values)


# ---------------------------------------------------------------------------- 3x3 algebra


def test_inverse3_matches_numpy_and_refuses_singular_matrices():
    rng = np.random.default_rng(3)
    a = rng.standard_normal((3, 3, 4, 50)) + 2.0 * np.eye(3)[:, :, None, None]
    plain = np.linalg.inv(np.moveaxis(a, (0, 1), (-2, -1)))
    fast = np.moveaxis(reference.inverse3(a), (0, 1), (-2, -1))
    scale = np.abs(plain).max(axis=(-2, -1), keepdims=True)
    cond = np.linalg.cond(np.moveaxis(a, (0, 1), (-2, -1)))[..., None, None]
    assert np.all(np.abs(fast - plain) <= 20 * np.finfo(float).eps * cond * scale)
    for bad in (0.0, np.nan):  # a zero row (det exactly 0), a NaN
        singular = a.copy()
        singular[2, :, 1, 7] = bad
        with pytest.raises(np.linalg.LinAlgError):
            reference.inverse3(singular)


def plain_tip_pinv(gain, jac, damping):
    """W = blockdiag(G_i^T G_i), J^+ = W^-1 J^T (J W^-1 J^T + lam^2 I)^-1 per instant."""
    n, k = gain.shape[:2]
    out = np.empty((n, k, 3, 3))
    for m in range(n):
        w = np.zeros((3 * k, 3 * k))
        for i in range(k):
            w[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = gain[m, i].T @ gain[m, i]
        w_inv_jt = np.linalg.solve(w, jac[m].T)
        jwj = jac[m] @ w_inv_jt
        lam = damping * np.trace(jwj) / 3.0
        out[m] = (w_inv_jt @ np.linalg.inv(jwj + lam**2 * np.eye(3))).reshape(k, 3, 3)
    return out


def test_tip_pinv_is_the_damped_weighted_pseudo_inverse(controller):
    rng = np.random.default_rng(4)
    cc = random_cc(rng, (40, 2), max_beta=1.8)
    bending = kinematics.bending_vector(cc)
    gain = controller.map.pressure_jacobian(bending)
    jac = kinematics.tip_jacobian(cc)
    gain_inv = reference.inverse3(np.ascontiguousarray(gain.transpose(2, 3, 1, 0)))
    jac_c = np.ascontiguousarray(jac.reshape(-1, 3, 2, 3).transpose(1, 3, 2, 0))
    for damping in (0.0, 0.05, 0.3):
        fast = reference._tip_pinv(gain_inv, jac_c, damping).transpose(3, 2, 0, 1)
        plain = plain_tip_pinv(gain, jac, damping)
        np.testing.assert_allclose(fast, plain, rtol=0, atol=1e-11 * np.abs(plain).max())


# ---------------------------------------------------------------------------- kinematics


def plain_tip(cc):
    """The paper's chain, one sample at a time: y = sum_i R_0(i-1) Q_i (rho = L / beta)."""
    out = np.empty(cc.shape[:-2] + (3,))
    for index in np.ndindex(cc.shape[:-2]):
        position, rotation = np.zeros(3), np.eye(3)
        for length, alpha, beta in cc[index]:
            if beta == 0.0:
                q, r = np.array([0.0, 0.0, length]), np.eye(3)
            else:
                rho, versine = length / beta, 2.0 * np.sin(0.5 * beta) ** 2  # 1 - cos beta
                q = rho * np.array([versine * np.cos(alpha), versine * np.sin(alpha), 0.0])
                q[2] = rho * np.sin(beta)
                ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
                rz = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1.0]])
                ry = np.array([[cb, 0, sb], [0, 1.0, 0], [-sb, 0, cb]])
                r = rz @ ry @ rz.T
            position = position + rotation @ q
            rotation = rotation @ r
        out[index] = position
    return out


@pytest.mark.parametrize("n_modules", [1, 2, 3])
def test_tip_and_jacobian_against_the_plain_chain_and_central_differences(n_modules):
    rng = np.random.default_rng(10 + n_modules)
    cc = random_cc(rng, (30, n_modules), max_beta=1.9)
    bending = kinematics.bending_vector(cc)
    components = kinematics_chain.components(bending)
    beta = np.hypot(components[1], components[2])
    tip, jac = kinematics_chain.tip_and_jacobian(components, beta)
    np.testing.assert_allclose(tip.T, plain_tip(cc), rtol=0, atol=1e-16)
    np.testing.assert_allclose(tip.T, kinematics.tip_pose(cc)[0], rtol=0, atol=1e-16)
    step = 1e-6
    for module in range(n_modules):
        for coordinate in range(3):
            plus, minus = bending.copy(), bending.copy()
            plus[:, module, coordinate] += step
            minus[:, module, coordinate] -= step
            difference = plain_tip(kinematics.cc_from_bending_vector(plus)) - plain_tip(
                kinematics.cc_from_bending_vector(minus)
            )
            np.testing.assert_allclose(
                jac[:, coordinate, module].T, difference / (2 * step), rtol=0, atol=2e-9
            )


# ---------------------------------------------------------------------------- prepare


def plain_prepare(controller, times, cc, duration, start=None, ramp_time=0.0, stiffness=None):
    """``reference.prepare`` as written before the fast paths (scipy, np.linalg, plain loops)."""
    ctl = controller
    feasible, n_clipped = ctl.make_feasible(cc)
    shift = np.linalg.norm(kinematics.tip_pose(feasible)[0] - kinematics.tip_pose(cc)[0], axis=-1)
    moved = np.any(
        np.abs(kinematics.bending_vector(feasible) - kinematics.bending_vector(cc)) > 1e-12, -1
    )
    bending = kinematics.bending_vector(feasible)
    jam = np.zeros(feasible.shape[:2]) if stiffness is None else np.asarray(stiffness, float)
    if times.size == 1:
        times = np.array([times[0], times[0] + reference.SINGLE_KNOT_SPAN])
        bending, jam = np.concatenate([bending, bending]), np.concatenate([jam, jam])
    span = times[-1] - times[0]
    interp = PchipInterpolator(times - times[0], bending, axis=0, extrapolate=False)
    n_ctrl = max(1, int(np.ceil(duration / ctl.control_period - 1e-9)) + 1)
    t_ctrl = np.arange(n_ctrl) * ctl.control_period
    t_eval = np.clip(t_ctrl, 0.0, span)
    s_ref, rate = interp(t_eval), interp.derivative()(t_eval)
    rate[t_ctrl > span] = 0.0
    if start is not None and ramp_time > 0:
        offset = np.asarray(start, dtype=float) - bending[0]
        weight, weight_rate = reference.ramp_weight(t_ctrl, ramp_time)
        s_ref = s_ref + weight[:, None, None] * offset
        rate = rate + weight_rate[:, None, None] * offset
    cc_ref = kinematics.cc_from_bending_vector(s_ref)
    p_elastic = ctl.map.pressures(s_ref + ctl.tau * rate)
    gain = ctl.map.pressure_jacobian(s_ref)
    jac = kinematics.tip_jacobian(cc_ref)
    return {
        "times": t_ctrl,
        "cc": cc_ref,
        "bending": s_ref,
        "rate": rate,
        "tip": kinematics.tip_pose(cc_ref)[0],
        "p_ff": p_elastic + ctl.statics.gravity_along(cc_ref),
        "p_elastic": p_elastic,
        "gain": gain,
        "gain_inv": np.linalg.inv(gain),
        "tip_pinv": plain_tip_pinv(gain, jac, ctl.gains.tip_damping),
        "stiffness": np.clip(PchipInterpolator(times - times[0], jam, axis=0)(t_eval), 0, 1),
        "knot_tip_shift": shift,
        "knot_moved": moved,
        "n_clipped": n_clipped,
        "interpolant": interp,
    }


EXACT = ["times", "cc", "bending", "rate", "p_ff", "p_elastic", "gain", "stiffness", "knot_moved"]
# round-off bounds, relative to each array's largest entry (the tip shift: to the tip's, 0.1 m)
CLOSE = {"tip": 1e-15, "gain_inv": 1e-14, "tip_pinv": 1e-13}


def trajectories(rng):
    t = np.linspace(0.0, 2.0, 51)
    cc = random_cc(rng, (51, 2), max_beta=2.3)  # some knots beyond the limits: projected
    cc[10:14] = cc[10]  # a hold
    yield "reach", t, cc, 2.01, {}
    yield "reach from home", t, cc, 2.01, {"start": cc[0] * 0.5, "ramp_time": 0.15}
    yield "hold", np.zeros(1), cc[:1], 0.3, {}
    yield "ramp", np.zeros(1), cc[:1], 0.3, {"start": cc[0] * 0.5, "ramp_time": 0.15}
    jam = np.clip(rng.uniform(-0.2, 1.2, (6, 2)), 0, 1)
    yield "jammed", np.linspace(0.3, 1.3, 6), cc[:6], 1.5, {"stiffness": jam}


def test_prepare_matches_the_plain_implementation(controller):
    ctl = controller
    for name, t, cc, duration, extra in trajectories(np.random.default_rng(7)):
        ramp_time = extra.pop("ramp_time", 0.0)
        settings = reference.ReferenceSettings(
            control_period=ctl.control_period,
            cmap=ctl.map,
            make_feasible=ctl.make_feasible,
            gravity_along=ctl.statics.gravity_along,
            tau=ctl.tau,
            tip_damping=ctl.gains.tip_damping,
        )
        ref = reference.prepare(t, cc, duration, settings, ramp_time=ramp_time, **extra)
        plain = plain_prepare(ctl, t, cc, duration, ramp_time=ramp_time, **extra)
        for field in EXACT:
            np.testing.assert_array_equal(getattr(ref, field), plain[field], err_msg=name + field)
        for field, rtol in CLOSE.items():
            expected = plain[field]
            np.testing.assert_allclose(
                getattr(ref, field), expected, rtol=0, atol=rtol * np.abs(expected).max()
            )
        np.testing.assert_allclose(ref.knot_tip_shift, plain["knot_tip_shift"], rtol=0, atol=1e-16)
        assert ref.n_clipped == plain["n_clipped"]
        assert ref.projection_tip_shift == pytest.approx(plain["knot_tip_shift"].max(), abs=1e-16)
        if name.startswith(
            "reach"
        ):  # the limits moved some knots: the changed-knot path is exercised
            assert ref.knot_moved.any() and ref.projection_tip_shift > 0
        when = np.linspace(-0.1, duration + 0.1, 401)
        np.testing.assert_array_equal(
            ref.interpolant(np.clip(when, 0, ref.interpolant.x[-1])),
            plain["interpolant"](np.clip(when, 0, plain["interpolant"].x[-1])),
        )
        # the run-time loop's flat and block forms
        n, k = ref.times.size, cc.shape[1]
        for i in range(k):
            block = slice(3 * i, 3 * i + 3)
            np.testing.assert_array_equal(ref.gain_block[:, block, block], ref.gain[:, i])
            np.testing.assert_array_equal(ref.gain_inv_block[:, block, block], ref.gain_inv[:, i])
        assert np.count_nonzero(ref.gain_block) <= n * k * 9
        np.testing.assert_array_equal(ref.tip_pinv_flat, ref.tip_pinv.reshape(n, 3 * k, 3))
        np.testing.assert_array_equal(ref.p_ff_flat, ref.p_ff.reshape(n, -1))

"""The chamber map's closed forms and the feasibility projection against straightforward
reference implementations (written out here), and the projection's behaviour."""

import numpy as np
import pytest

from stiffflop_sim.control import feasibility_solve as solve
from stiffflop_sim.control.controller import CCController
from stiffflop_sim.control.feasibility import Projector
from stiffflop_sim.control.feasibility_box import box_lstsq, box_lstsq_batch
from stiffflop_sim.kinematics import cc as kinematics
from stiffflop_sim.physics.statics import VECTORISED_POSES


def _bending_samples(cmap, n, seed=0):
    """Bending vectors (n, K, 3) over the workspace: L in [L0, 1.3 L0], |b| up to 2 rad."""
    rng = np.random.default_rng(seed)
    k = cmap.rest_length.size
    length = cmap.rest_length * (1.0 + 0.3 * rng.random((n, k)))
    bend = rng.uniform(-1.4, 1.4, (n, k, 2))
    return np.concatenate([length[..., None], bend], axis=-1)


def _reference_pressures(cmap, bending):
    """The module docstring's map, term by term, one sample at a time."""
    out = np.empty(bending.shape)
    for n, sample in enumerate(bending):
        for i, (length, bx, by) in enumerate(sample):
            force = cmap.axial_stiffness[i] * (length - cmap.rest_length[i])
            gain = cmap.bend_stiffness[i] + cmap.bend_stiffness3[i] * (bx * bx + by * by)
            mx, my = -gain * bx, -gain * by
            for c in range(3):
                area, offset = cmap.chamber_area[i, c], cmap.chamber_offset[i, c]
                theta = cmap.chamber_angle[i, c]
                out[n, i, c] = force / (3.0 * area) + 2.0 * (
                    mx * np.cos(theta) + my * np.sin(theta)
                ) / (3.0 * area * offset)
    return out


def test_the_vectorised_map_is_the_written_out_one(controller):
    cmap = controller.map
    bending = _bending_samples(cmap, 50)
    # the same expressions, the constant factors computed once: the same numbers
    np.testing.assert_array_equal(cmap.pressures(bending), _reference_pressures(cmap, bending))


def test_the_closed_form_jacobian_is_the_central_difference_of_the_map(controller):
    cmap = controller.map
    bending = _bending_samples(cmap, 200, seed=1)
    jac = cmap.pressure_jacobian(bending)
    step = 1e-6  # the map is a cubic: the truncation error is step^2 k_bend3, ~1e-12 relative
    for c in range(3):
        delta = np.zeros(3)
        delta[c] = step
        numeric = (cmap.pressures(bending + delta) - cmap.pressures(bending - delta)) / (2 * step)
        # round-off of the difference: |p| eps / step ~ 1e5 Pa * 2e-16 / 1e-6 ~ 2e-5 Pa/m
        # on entries up to 5e6 Pa/m
        np.testing.assert_allclose(jac[..., c], numeric, rtol=0, atol=1e-3)
    assert np.abs(jac[..., 1:]).max() > 1e4  # the bending columns are not trivially zero


def test_the_closed_form_inverse_jacobian_is_the_numerical_inverse(controller):
    cmap = controller.map
    bending = _bending_samples(cmap, 500, seed=4)
    inverse = cmap.bending_jacobian(bending)
    reference = np.linalg.inv(cmap.pressure_jacobian(bending))
    scale = np.abs(reference).max(axis=(-1, -2), keepdims=True)
    # a different order of the same operations: round-off (measured 5e-16 of the largest entry)
    np.testing.assert_allclose(inverse / scale, reference / scale, rtol=0, atol=1e-13)


def test_the_jacobians_of_one_module_are_that_module_of_the_full_map(controller):
    cmap = controller.map
    bending = _bending_samples(cmap, 7, seed=2)
    for name in ("pressure_jacobian", "bending_jacobian"):
        full = getattr(cmap, name)(bending)
        for i in range(cmap.rest_length.size):
            one = getattr(cmap.module(i), name)(bending[:, i : i + 1])[:, 0]
            np.testing.assert_array_equal(one, full[:, i])


# ---- the projections against plain references ----------------------------------------------


def _reference_keep_tip(projector, target, clipped):
    """The tip projection of one sample (K, 3), written plainly: every iterate's pressures
    evaluated afresh, each box problem solved cold, the answer re-checked."""
    limits, cmap, metric = projector.limits, projector.map, projector.metric.ravel()
    k = clipped.shape[0]
    goal = kinematics.tip_pose(target)[0]
    s_goal = kinematics.bending_vector(clipped).ravel()
    lo, hi = (limits.lo + solve.BAND_INSET).ravel(), (limits.hi - solve.BAND_INSET).ravel()
    upper = (1.0 + limits.max_elongation) * limits.rest_length
    s_now, moved, best, best_cost = s_goal.copy(), np.inf, None, np.inf
    for _ in range(solve.TIP_PROJECTION_ITERATIONS):
        cc_now = kinematics.cc_from_bending_vector(s_now.reshape(k, 3))
        p_now = projector.pressures(cc_now[None])[0].ravel()
        tip = kinematics.tip_pose(cc_now)[0]
        inside = not limits.outside_band(p_now.reshape(k, 3)).any()
        within = limits.within(cc_now) and np.all(cc_now[:, 0] <= upper)
        cost = solve.TIP_WEIGHT**2 * np.sum((tip - goal) ** 2) + np.sum(
            (metric * (s_now - s_goal)) ** 2
        )
        if inside and within and cost < best_cost:
            best, best_cost = cc_now, cost
        if moved < solve.TIP_PROJECTION_TOL and inside:
            break
        inv = np.zeros((3 * k, 3 * k))
        for i, block in enumerate(cmap.pressure_jacobian(s_now.reshape(k, 3))):
            inv[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = np.linalg.inv(block)
        jac = kinematics.tip_jacobian(cc_now) @ inv
        a_mat = np.vstack([solve.TIP_WEIGHT * jac, metric[:, None] * inv])
        b_vec = np.concatenate(
            [solve.TIP_WEIGHT * (goal - tip + jac @ p_now), metric * (s_goal - s_now + inv @ p_now)]
        )
        step = inv @ (box_lstsq(a_mat, b_vec, lo, hi) - p_now)
        s_now, moved = s_now + step, np.max(np.abs(step * metric))
    result = limits.clip(kinematics.cc_from_bending_vector(s_now.reshape(k, 3)))
    if not limits.outside_band(projector.pressures(result[None])[0]).any():
        return result, True
    return best, False


def _reference_project_modules(projector, cc_n):
    """The per-module projection of one sample, module by module, gravity evaluated afresh."""
    limits, clipped = projector.limits, cc_n.copy()
    for _ in range(solve.GRAVITY_PASSES):
        p_grav = projector.gravity(clipped[None])[0]
        bending = kinematics.bending_vector(clipped)
        bad = limits.outside_band(projector.map.pressures(bending) + p_grav)
        if not bad.any():
            break
        for i in np.flatnonzero(bad):
            one, scale = projector.map.module(int(i)), projector.metric[i]
            lo, hi = limits.lo[i] + solve.BAND_INSET, limits.hi[i] - solve.BAND_INSET
            current = bending[i].copy()
            for _ in range(solve.MODULE_PROJECTION_PASSES):
                p0 = one.pressures(current[None])[0] + p_grav[i]
                inv = np.linalg.inv(one.pressure_jacobian(current[None])[0])
                a_mat = scale[:, None] * inv
                b_vec = scale * (bending[i] - current) + a_mat @ p0
                current = current + inv @ (box_lstsq(a_mat, b_vec, lo, hi) - p0)
            bending[i] = current
        clipped = limits.clip(kinematics.cc_from_bending_vector(bending))
    return clipped


@pytest.fixture(scope="module")
def infeasible(controller):
    """Seeded targets (T, K, 3) in the kinematic workspace that need pressures outside the
    band, consecutive and far apart (no warm start between them)."""
    rng = np.random.default_rng(7)
    rest, limits = controller.map.rest_length, controller.limits
    out = []
    while len(out) < 12:
        cc = np.stack(
            [rest * (1 + 0.2 * rng.random(2)), rng.uniform(-np.pi, np.pi, 2), rng.random(2)], -1
        )
        if limits.outside_band(controller.projector.pressures(limits.clip(cc)[None])).any():
            out.append(cc)
    return np.array(out)


def test_the_tip_projection_is_the_plain_one_sample_by_sample(controller, infeasible):
    projector = controller.projector
    fast, _ = projector.make_feasible(infeasible)
    clipped = controller.limits.clip(infeasible)
    n_converged = 0
    for n in range(len(infeasible)):
        reference, converged = _reference_keep_tip(projector, infeasible[n], clipped[n])
        n_converged += converged
        if converged:  # a sample that did not converge falls back: compared below
            # the same iterates up to round-off: the first one is the band check's shape as
            # given, not its bending-vector round trip
            np.testing.assert_allclose(
                kinematics.bending_vector(fast[n]),
                kinematics.bending_vector(reference),
                rtol=0,
                atol=1e-9,
            )
    assert n_converged >= 10  # the comparison covers most samples (measured: 12 of 12)


def test_the_module_projection_is_the_plain_one_module_by_module(scene_module, infeasible):
    fast, _ = scene_module.make_feasible(infeasible)
    clipped = scene_module.limits.clip(infeasible)
    for n in range(len(infeasible)):
        reference = _reference_project_modules(scene_module.projector, clipped[n])
        np.testing.assert_allclose(
            kinematics.bending_vector(fast[n]),
            kinematics.bending_vector(reference),
            rtol=0,
            atol=1e-12,
        )


@pytest.fixture(scope="module")
def scene_module(controller):
    return CCController(controller.model, chamber_map=controller.map, feasibility="module")


def test_a_box_solve_from_any_start_in_the_box_is_the_cold_solve():
    rng = np.random.default_rng(5)
    a_mat = rng.standard_normal((60, 9, 6)) + 2.0 * np.eye(9, 6)
    b_vec = 3.0 * rng.standard_normal((60, 9))
    lo, hi = -rng.random(6), rng.random(6)
    cold = box_lstsq_batch(a_mat, b_vec, lo, hi)
    assert 10 < np.sum(np.any((cold == lo) | (cold == hi), axis=-1))  # bounds active
    # from random points of the box, from its corners, and from the answer itself
    starts = [lo + (hi - lo) * rng.random((60, 6)), np.where(rng.random((60, 6)) < 0.5, lo, hi)]
    for start in [*starts, cold]:
        warm = box_lstsq_batch(a_mat, b_vec, lo, hi, start)
        np.testing.assert_allclose(warm, cold, rtol=0, atol=1e-12)


def test_feasible_targets_are_kept_and_cost_one_gravity_evaluation(controller):
    projector = controller.projector
    calls = []

    def counted(cc):
        calls.append(cc.shape[0])
        return controller.statics.gravity_along(cc)

    cc = np.tile([[0.07, 0.3, 0.3], [0.07, -1.0, 0.2]], (5, 1, 1))
    clipped = controller.limits.clip(cc)
    assert not controller.limits.outside_band(projector.pressures(clipped)).any()
    counting = Projector(controller.map, controller.limits, gravity=counted)
    feasible, moved = counting.make_feasible(cc)
    assert moved == 0 and calls == [5]
    np.testing.assert_array_equal(feasible, clipped)


def test_the_tip_projection_evaluates_gravity_once_per_iterate(controller, infeasible):
    rows = []

    def counted(cc):
        rows.append(cc.shape[0])
        return controller.statics.gravity_along(cc)

    counting = Projector(controller.map, controller.limits, gravity=counted)
    feasible, _ = counting.make_feasible(infeasible)
    np.testing.assert_array_equal(feasible, controller.projector.make_feasible(infeasible)[0])
    # the band check (all samples), then one evaluation per Gauss-Newton iterate after the
    # first (whose pressures are the band check's), on the samples still going, and no
    # re-check of answers whose pressures were checked (measured: 12, 12, 12, 11, 9, 5, 2;
    # before: 12, then 12, 12, 12, 11, 9, 5, 2 and the re-check of all 12)
    # (7 evaluations; 10 was the iteration limit when this was measured, 30 since)
    assert rows[0] == len(infeasible) and len(rows) <= 10
    assert np.all(np.diff(rows[1:]) <= 0)  # only fewer samples each time
    assert rows[-1] < len(infeasible)


def test_a_held_sample_is_projected_once_and_as_alone(controller, infeasible):
    rows = []

    def counted(cc):
        rows.append(cc.shape[0])
        return controller.statics.gravity_along(cc)

    held = np.repeat(infeasible, 3, axis=0)  # each sample held for three samples
    counting = Projector(controller.map, controller.limits, gravity=counted)
    feasible, moved = counting.make_feasible(held)
    # all 12 converge alone (the reference test), so no warm start tells the holds apart
    alone, moved_alone = controller.projector.make_feasible(infeasible)
    np.testing.assert_array_equal(feasible, np.repeat(alone, 3, axis=0))
    assert moved == 3 * moved_alone
    # the band check sees all 36; the Gauss-Newton steps only the 12 distinct samples
    assert rows[0] == held.shape[0] and max(rows[1:]) <= len(infeasible)


# Two successive targets of the helix recording's reach (``recordings.helix``, RWR run 0 of
# ``scripts/recordings_study.py --recordings helix --runs 8``, the motion's samples 46 and 47 of
# 51, of a policy on the line from its kept mean): their tip projections need 13 and 11
# Gauss-Newton steps.  With 10 neither found a feasible iterate, and the fallback per module
# left their tips 1.35 and 1.57 mm off (docs/recordings_study.md).
SLOW_PAIR = np.array(
    [
        [
            [0.05780131648131551, -0.9898584823974127, 0.6805797124469627],
            [0.06005619843790977, 0.5833827987529278, 0.7111848430680567],
        ],
        [
            [0.057792478563272034, -0.9733967554072571, 0.6880436577300824],
            [0.060037758000377646, 0.6176798084790969, 0.7218384278935959],
        ],
    ]
)


def test_a_slowly_converging_tip_projection_is_not_cut_short(controller):
    feasible, moved = controller.projector.make_feasible(SLOW_PAIR)
    assert moved == 4  # both modules of both targets need the projection
    off = [
        np.linalg.norm(kinematics.tip_pose(f)[0] - kinematics.tip_pose(t)[0])
        for f, t in zip(feasible, SLOW_PAIR, strict=True)
    ]
    # measured: 0.0196 and 0.0197 mm (at most 10 steps: 1.35 and 1.57 mm)
    assert max(off) < 5e-5


def _family(controller, seed: int = 3) -> list[np.ndarray]:
    """Trajectories of every kind the projection treats apart: fine paths through infeasible
    shapes (warm starts), holds, jumps, one sample, a feasible one, the slow pair and a knot
    whose tip projection finds no feasible iterate (the per-module fallback)."""
    rng = np.random.default_rng(seed)
    rest = controller.map.rest_length
    family = []
    for n in (40, 25, 12):
        ends = np.stack(
            [
                np.stack(
                    [rest * (1 + 0.2 * rng.random(2)), rng.uniform(-3, 3, 2), rng.random(2)], -1
                )
                for _ in range(2)
            ]
        )
        weights = np.linspace(0.0, 1.0, n)[:, None, None]
        family.append((1 - weights) * ends[0] + weights * ends[1])
    family.append(np.repeat(family[2][::3], 3, axis=0))  # holds
    family.append(family[0][[0, 39, 1, 38]])  # jumps
    family.append(family[1][:1])  # one sample
    straight = np.zeros((5, 2, 3))
    straight[..., 0] = rest
    family.append(straight)  # feasible throughout
    family.append(SLOW_PAIR)
    family.append(np.array([[[0.075, -0.6984, 1.9624], [0.0721, 1.4661, 0.8301]]]))
    # a path of 30 samples (seeded search, trial 1 of 200) on which a sample that does not
    # converge from its clipped target is tried again from its neighbour's answer
    ends = np.array(
        [
            [[0.0628611, 1.37793268, 1.79476838], [0.05050382, -1.94606628, 1.31219183]],
            [[0.05449571, -2.83008197, 1.50593662], [0.05634035, -2.25430034, 1.47078427]],
        ]
    )
    weights = np.linspace(0.0, 1.0, 30)[:, None, None]
    family.append((1 - weights) * ends[0] + weights * ends[1])
    # and the same path in 200 samples: a projection of its own evaluates the gravity load of
    # more than VECTORISED_POSES samples by the other route (``statics.gravity_along``)
    weights = np.linspace(0.0, 1.0, 200)[:, None, None]
    family.append((1 - weights) * ends[0] + weights * ends[1])
    return family


def test_trajectories_projected_together_get_their_numbers_alone(controller, monkeypatch):
    """``make_feasible_many``: one batch of tip projections for every trajectory, each
    trajectory's answer to the bit as projected alone, in any order and company."""
    family = _family(controller)
    alone = [controller.projector.make_feasible(cc) for cc in family]
    retried, fallbacks = [], []
    warm_retries, project_modules = Projector._warm_retries, Projector._project_modules

    def counted_retries(self, *arguments):
        retried.append(warm_retries(self, *arguments).size)
        return warm_retries(self, *arguments)

    def counted_fallbacks(self, *arguments):
        fallbacks.append(1)
        return project_modules(self, *arguments)

    monkeypatch.setattr(Projector, "_warm_retries", counted_retries)
    monkeypatch.setattr(Projector, "_project_modules", counted_fallbacks)
    together = controller.projector.make_feasible_many(family)
    assert sum(retried) > 0 and fallbacks  # the family reaches the warm starts and fallbacks
    long = family[-1]
    assert controller.limits.outside_band(controller.projector.pressures(long)).any(-1).sum() > (
        VECTORISED_POSES
    )
    for (a, moved_a), (b, moved_b) in zip(alone, together, strict=True):
        np.testing.assert_array_equal(a, b)
        assert moved_a == moved_b
    order = np.random.default_rng(0).permutation(len(family))
    shuffled = controller.projector.make_feasible_many([family[i] for i in order])
    for i, (b, _) in zip(order, shuffled, strict=True):
        np.testing.assert_array_equal(alone[i][0], b)


def test_the_controller_keeps_a_batchs_projections_for_each_run(controller, monkeypatch):
    family = _family(controller, seed=4)
    alone = [controller.projector.make_feasible(cc)[0] for cc in family]
    controller.make_feasible_many(family)
    calls = []
    monkeypatch.setattr(
        controller.projector, "make_feasible", lambda cc: calls.append(cc) or (cc, 0)
    )
    for cc, expected in zip(family, alone, strict=True):
        np.testing.assert_array_equal(controller.make_feasible(cc)[0], expected)
        np.testing.assert_array_equal(controller.make_feasible(cc[:1])[0], expected[:1])
    assert not calls  # every answer was kept, prefixes included

"""The chain model against closed-form beam and constant-curvature theory.

Each test settles the arm to rest (max |qvel| below ``REST_QVEL``) and compares one
static quantity with theory:

1. one chamber at pressure p, gravity off: the backbone (module base, joint
   positions, module tip) lies on a circle, and the bending plane points away from
   the chamber, alpha = theta_k + pi; at 60 kPa beta = M L0 / (E I), M = A p d;
2. three chambers at equal p, gravity off: no lateral tip motion, and the strain
   (L - L0) / L0 = 3 A p / (E A_m);
3. gravity only, horizontal one-module cantilever: tip deflection
   w L^4 / (8 E I), w = rho A_m g (Euler-Bernoulli, small deflection).

Measured on the default chain (N = 10 links per module, MuJoCo 4.0.1): circle
deviation 0.033 % of L at 60 kPa and 0.14 % at p_max; alpha error 0.22 deg at
60 kPa and 3.4 deg at p_max for chambers 1 and 2 (0 for chamber 0, whose plane is
a hinge plane); strain error < 1e-4 %; cantilever -0.55 %.
"""

import functools
import math

import mujoco
import numpy as np
import pytest

from stiffflop_sim import model
from stiffflop_sim.params import DEFAULT, RobotParams
from stiffflop_sim.robot import ArmLayout

REST_QVEL = 1e-7  # rad/s or m/s: "at rest"
MAX_SETTLE_TIME = 15.0  # s of simulated time
P_MAX = DEFAULT.module.max_pressure
N_SEG = DEFAULT.sim.segments_per_module

# The hinge pair Rx(a) Ry(b) at every joint is not isotropic: to second order it
# adds a twist a*b/2 about the link axis, which would rotate the bending plane of an
# oblique bend (3.4 deg at p_max with N = 10). The generator alternates the hinge
# order per joint (x-y, y-x), so the twists cancel pairwise; this test guards that.


def name_id(m: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    index = mujoco.mj_name2id(m, obj, name)
    assert index >= 0, f"no {obj.name} named {name!r}"
    return index


def settle(m: mujoco.MjModel, ctrl: np.ndarray) -> mujoco.MjData:
    """Hold ``ctrl`` (nu,) from the reference pose until max |qvel| < REST_QVEL."""
    d = mujoco.MjData(m)
    d.ctrl[:] = ctrl
    while d.time < MAX_SETTLE_TIME:
        for _ in range(100):
            mujoco.mj_step(m, d)
        if np.abs(d.qvel).max() < REST_QVEL:
            break
    assert np.isfinite(d.qpos).all()
    assert np.abs(d.qvel).max() < REST_QVEL, f"not at rest after {d.time:.1f} s"
    assert not any(d.warning[w].number for w in range(mujoco.mjtWarning.mjNWARNING))
    return d


@functools.cache
def weightless_arm() -> tuple[mujoco.MjModel, ArmLayout]:
    m = model.build_model(DEFAULT.replace(sim__gravity=0.0))
    return m, ArmLayout(m)


@functools.cache
def settled_one_chamber(module: int, chamber: int, pressure: float) -> mujoco.MjData:
    m, layout = weightless_arm()
    pressures = np.zeros((layout.n_modules, 3))
    pressures[module - 1, chamber] = pressure
    return settle(m, layout.ctrl_from_pressures(pressures))


def backbone_points(m: mujoco.MjModel, d: mujoco.MjData, module: int) -> np.ndarray:
    """Module base, the N joint positions (link origins) and the module tip, (N + 2, 3)."""
    base = d.site_xpos[name_id(m, mujoco.mjtObj.mjOBJ_SITE, f"m{module}_base")]
    tip = d.site_xpos[name_id(m, mujoco.mjtObj.mjOBJ_SITE, f"m{module}_tip")]
    joints = [
        d.xpos[name_id(m, mujoco.mjtObj.mjOBJ_BODY, f"m{module}_link{j}")] for j in range(N_SEG)
    ]
    return np.vstack([base, *joints, tip])


def fit_circle_3d(points: np.ndarray) -> tuple[float, np.ndarray]:
    """Best circle through ``points`` (n, 3): radius and each point's 3-D distance from it.

    The plane is the SVD plane through the centroid; in it, the algebraic (Kasa) fit
    x^2 + y^2 = 2 c . x + (r^2 - |c|^2) is linear least squares.
    """
    centred = points - points.mean(axis=0)
    _, _, (e1, e2, normal) = np.linalg.svd(centred)
    xy = np.column_stack([centred @ e1, centred @ e2])
    design = np.column_stack([2.0 * xy, np.ones(len(xy))])
    solution, *_ = np.linalg.lstsq(design, (xy**2).sum(axis=1), rcond=None)
    centre = solution[:2]
    radius = math.sqrt(solution[2] + centre @ centre)
    in_plane = np.linalg.norm(xy - centre, axis=1) - radius
    out_of_plane = centred @ normal
    return radius, np.hypot(in_plane, out_of_plane)


def wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def test_circle_fit_recovers_an_exact_circle():
    t = np.linspace(0.0, 2.0, 12)
    radius = 0.03
    rot, _ = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))
    points = np.column_stack([radius * np.cos(t), radius * np.sin(t), np.zeros_like(t)]) @ rot.T
    fitted, deviation = fit_circle_3d(points + 0.1)
    assert fitted == pytest.approx(radius, rel=1e-9)
    assert deviation.max() < 1e-12


# --------------------------------------------------- 1. one chamber: constant curvature

ONE_CHAMBER_CASES = [
    (module, chamber, pressure)
    for module in (1, 2)
    for chamber in range(3)
    for pressure in (60e3, P_MAX)
]


@pytest.mark.parametrize(("module", "chamber", "pressure"), ONE_CHAMBER_CASES)
def test_one_chamber_bends_the_backbone_into_a_circle(module, chamber, pressure):
    m, layout = weightless_arm()
    d = settled_one_chamber(module, chamber, pressure)
    length = layout.module_states(d)[module - 1, 0]
    radius, deviation = fit_circle_3d(backbone_points(m, d, module))
    assert deviation.max() <= 0.01 * length, f"{100 * deviation.max() / length:.3f} % of L"
    # a constant-curvature arc of length L and angle beta has radius L / beta
    beta = layout.module_states(d)[module - 1, 2]
    assert radius == pytest.approx(length / beta, rel=0.01)
    # the other module stays straight
    assert layout.module_states(d)[2 - module, 2] < 1e-6


@pytest.mark.parametrize(
    ("module", "chamber", "pressure"),
    [case for case in ONE_CHAMBER_CASES],
)
def test_one_chamber_bends_away_from_that_chamber(module, chamber, pressure):
    _, layout = weightless_arm()
    d = settled_one_chamber(module, chamber, pressure)
    _, alpha, beta = layout.module_states(d)[module - 1]
    theta = layout.chamber_angle[module - 1, chamber]
    assert beta > 0.3
    error = wrap(alpha - (theta + math.pi))
    assert abs(error) <= math.radians(1.0), f"alpha off by {math.degrees(error):.3f} deg"


@pytest.mark.parametrize("module", [1, 2])
def test_one_chamber_bending_angle_matches_beam_theory(module):
    """beta = M L0 / (E I) with M = A p d, in the moderate range (60 kPa, beta ~ 0.6 rad)."""
    pressure = 60e3
    _, layout = weightless_arm()
    d = settled_one_chamber(module, 0, pressure)
    mod, material = DEFAULT.module, DEFAULT.material
    moment = mod.chamber_area * pressure * mod.chamber_offset
    beta_theory = moment * mod.rest_length / (material.youngs_modulus * mod.second_moment)
    assert layout.module_states(d)[module - 1, 2] == pytest.approx(beta_theory, rel=0.02)


# ------------------------------------------------ 2. three chambers: pure elongation


@pytest.mark.parametrize("module", [1, 2])
@pytest.mark.parametrize("pressure", [20e3, 50e3, 100e3])
def test_equal_pressures_elongate_without_bending(module, pressure):
    m, layout = weightless_arm()
    pressures = np.zeros((layout.n_modules, 3))
    pressures[module - 1] = pressure
    d = settle(m, layout.ctrl_from_pressures(pressures))
    tip = layout.tip_position(d)
    assert math.hypot(tip[0], tip[1]) <= 1e-6
    base_site, tip_site = layout.module_base_sites[module - 1], layout.module_tip_sites[module - 1]
    length = np.linalg.norm(d.site_xpos[tip_site] - d.site_xpos[base_site])
    mod = DEFAULT.module
    force = 3.0 * mod.chamber_area * pressure  # F = 3 A p
    strain_theory = force / (DEFAULT.material.youngs_modulus * mod.matrix_area)
    strain = (length - mod.rest_length) / mod.rest_length
    assert strain == pytest.approx(strain_theory, rel=0.01)
    other = layout.module_lengths(d)[2 - module]
    # the XML stores link offsets to 6 significant digits (l = L0/12 = 4.16667 mm)
    assert other == pytest.approx(mod.rest_length, rel=2e-6)


# ------------------------------------------------------ 3. gravity: Euler-Bernoulli


def test_horizontal_cantilever_sags_as_euler_bernoulli():
    """One module, base axis along world +x, gravity -z: tip sag = w L^4 / (8 E I).

    The full two-module arm sags w L^4/(8 E I) = 22.5 % of its length (not small
    deflection; the chain then gives 3.7 % less), so this uses one module: 2.8 % of
    L, slope 0.04 rad. The chain lumps the compliance at N joints and clamps the
    first half link; the measured deviation is -0.55 %.
    """
    params = RobotParams(n_modules=1)
    spec = model.build_robot_spec(params)
    half = math.sqrt(0.5)
    spec.body("mount").quat = [half, 0.0, half, 0.0]  # base z -> world +x
    m = spec.compile()
    base = name_id(m, mujoco.mjtObj.mjOBJ_SITE, "base")
    tip = name_id(m, mujoco.mjtObj.mjOBJ_SITE, "m1_tip")
    d0 = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d0)
    np.testing.assert_allclose(d0.site_xmat[base].reshape(3, 3)[:, 2], [1.0, 0.0, 0.0], atol=1e-12)
    d = settle(m, np.zeros(m.nu))
    sag = d0.site_xpos[tip, 2] - d.site_xpos[tip, 2]
    mod, material = params.module, params.material
    w = material.density * mod.matrix_area * params.sim.gravity  # N/m
    theory = w * mod.rest_length**4 / (8.0 * material.youngs_modulus * mod.second_moment)
    assert theory / mod.rest_length < 0.05  # small-deflection regime
    assert sag == pytest.approx(theory, rel=0.10)

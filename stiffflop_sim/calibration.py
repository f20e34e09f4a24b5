"""Identification of the static chamber map from the physics model.

The closed-form chamber map (the statics of three chambers of area A at radius d and
angles theta_k, 120 deg apart: the sums of their forces A p_k and of the moments of those
forces about the module axis) relates the three chamber pressures p_k of a module to its
net axial force and bending moment,

    F = A * sum_k p_k,        M = A * d * sum_k p_k [cos theta_k, sin theta_k],

and so, for a target force F and moment vector M,

    p_k = F / (3 A) + 2 (M_x cos theta_k + M_y sin theta_k) / (3 A d).

A pressurised chamber lengthens its own side, so the module bends *away* from
it: a bend towards alpha needs M = -m(beta) [cos alpha, sin alpha].

What beam theory cannot give exactly is the module's static response to F and
M in the discretised, geometrically non-linear chain (moment arms shrink as the
links rotate). ``identify`` measures it on the physics, gravity off, module by
module, and fits

    L = L_rest + F / k_axial,        m(beta) = k_bend * beta + k_bend3 * beta^3.

The result is stored: ``models/stiffflop/calibration.json`` for the committed
model (a test checks it against a fresh identification; it ships as package data,
``resources.CALIBRATION_JSON``), ``models/stiffflop_k{K}/calibration.json`` for the committed
K-module arms (``resources.calibration_json(K)``, written by ``stiffflop model --modules K``),
and a per-user cache (``$XDG_CACHE_HOME/stiffflop``)
for any other model, keyed by ``robot.model_fingerprint``. A file that cannot be read
gives a warning naming it, and the map is identified again.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import os
import pathlib
import warnings

import mujoco
import numpy as np

from . import resources
from .atomic import atomic_write_json
from .resources import CALIBRATION_JSON
from .robot import ArmLayout, model_fingerprint

__all__ = ["ChamberMap", "identify", "load_or_identify", "COMMITTED_CALIBRATION"]

COMMITTED_CALIBRATION = CALIBRATION_JSON  # the committed model's map, shipped as package data
# Seconds each static experiment settles.  1.5 s: the committed two-module map (a 4 s settle
# moves its k_bend by 0.7 %).  A longer chain settles more slowly: on the three-module arm, at
# 1.5 s the proximal module is still moving (bend-fit rms 7.4e-3 N m, k_bend 9.7 % above the
# 8 s value), at 4 s its rms is 1.1e-3 N m, at 8 s 9e-5 N m and the three modules' k_bend agree
# within 0.2 % (as identical modules must) and with the two-module arm's 4 s value.
SETTLE_TIME = 1.5  # s, K <= 2
LONG_ARM_SETTLE_TIME = 8.0  # s, K >= 3


@dataclasses.dataclass(frozen=True)
class ChamberMap:
    """Identified static map of every module, arrays of shape (K,)."""

    fingerprint: str
    rest_length: np.ndarray  # m, L at zero pressure, gravity off
    axial_stiffness: np.ndarray  # N/m, dF/dL
    bend_stiffness: np.ndarray  # N m/rad, linear term of m(beta)
    bend_stiffness3: np.ndarray  # N m/rad^3, cubic term of m(beta)
    chamber_area: np.ndarray  # (K, 3) m^2
    chamber_offset: np.ndarray  # (K, 3) m
    chamber_angle: np.ndarray  # (K, 3) rad
    max_pressure: np.ndarray  # (K, 3) Pa
    max_bend: np.ndarray  # rad, beta at p_max in one chamber: the largest bend measured
    fit_rms: dict  # residuals of the identification fits, for the record

    def __post_init__(self):
        # the map's constant factors, once: P(s) is evaluated thousands of times per rollout
        # (the same expressions as written out in ``pressures``, so the same numbers)
        angle = np.asarray(self.chamber_angle, dtype=float)
        area, offset = np.asarray(self.chamber_area), np.asarray(self.chamber_offset)
        object.__setattr__(self, "_cos", np.cos(angle))
        object.__setattr__(self, "_sin", np.sin(angle))
        object.__setattr__(self, "_force_den", 3.0 * area)  # p from F: F / (3 A)
        object.__setattr__(self, "_moment_den", 3.0 * area * offset)  # p from M: 2 M / (3 A d)
        # p = C [F, Mx, My] per module, C[c] = [1, 2 cos, 2 sin]_c / [3 A, 3 A d, 3 A d]_c
        statics = np.stack(
            [
                1.0 / self._force_den,
                2.0 * self._cos / self._moment_den,
                2.0 * self._sin / self._moment_den,
            ],
            axis=-1,
        )  # (K, 3 chambers, 3 loads)
        object.__setattr__(self, "_loads_from_pressures", np.linalg.inv(statics))  # C^-1

    # ---- closed-form map -------------------------------------------------------------
    def pressures(self, bending: np.ndarray) -> np.ndarray:
        """Chamber pressures (..., K, 3) for bending-vector targets (..., K, 3).

        ``bending`` rows are [L, bx, by] = [L, beta cos(alpha), beta sin(alpha)].
        Unclipped: negative or > p_max entries mean the target is infeasible.
        """
        bending = np.asarray(bending, dtype=float)
        length, bx, by = bending[..., 0], bending[..., 1], bending[..., 2]
        force = self.axial_stiffness * (length - self.rest_length)  # F = k_a (L - L_rest)
        beta_sq = bx * bx + by * by
        gain = self.bend_stiffness + self.bend_stiffness3 * beta_sq  # m(beta)/beta
        mx, my = -gain * bx, -gain * by  # bend towards alpha: M = -m(beta) u(alpha)
        return (
            force[..., None] / self._force_den
            + 2.0 * (mx[..., None] * self._cos + my[..., None] * self._sin) / self._moment_den
        )

    def pressure_jacobian(self, bending: np.ndarray) -> np.ndarray:
        """d p / d [L, bx, by] per module, (..., K, 3 chambers, 3 coordinates), in closed form:
        dF/dL = k_a, and with M = -(k_bend + k_bend3 beta^2) [bx, by],
        dM_c/db_e = -(k_bend + k_bend3 beta^2) delta_ce - 2 k_bend3 b_c b_e."""
        bending = np.asarray(bending, dtype=float)
        dmx_dbx, cross, dmy_dby = self._moment_gradient(bending)
        out = np.empty(bending.shape + (3,))
        out[..., 0] = np.broadcast_to(
            (self.axial_stiffness[..., None] / self._force_den), out.shape[:-1]
        )
        cos_t, sin_t = self._cos, self._sin
        out[..., 1] = (
            2.0 * (dmx_dbx[..., None] * cos_t + cross[..., None] * sin_t) / self._moment_den
        )
        out[..., 2] = (
            2.0 * (cross[..., None] * cos_t + dmy_dby[..., None] * sin_t) / self._moment_den
        )
        return out

    def _moment_gradient(self, bending: np.ndarray) -> tuple:
        """dM/db (each (..., K)): dMx/dbx, dMx/dby = dMy/dbx, dMy/dby, of
        M = -(k_bend + k_bend3 beta^2) [bx, by]."""
        bx, by = bending[..., 1], bending[..., 2]
        gain = self.bend_stiffness + self.bend_stiffness3 * (bx * bx + by * by)
        cross = -2.0 * self.bend_stiffness3 * bx * by
        return (
            -gain - 2.0 * self.bend_stiffness3 * bx * bx,
            cross,
            -gain - 2.0 * self.bend_stiffness3 * by * by,
        )

    def bending_jacobian(self, bending: np.ndarray) -> np.ndarray:
        """d [L, bx, by] / d p per module, (..., K, 3 coordinates, 3 chambers): the inverse of
        ``pressure_jacobian``, in closed form.  G = C D with C the chambers' constant statics
        (p = C [F, Mx, My]) and D = blockdiag(k_a, dM/db), so G^-1 = D^-1 C^-1 with C^-1 once
        per map and the 2x2 dM/db inverted by its adjugate."""
        bending = np.asarray(bending, dtype=float)
        dmx_dbx, cross, dmy_dby = self._moment_gradient(bending)
        det = dmx_dbx * dmy_dby - cross * cross
        loads = self._loads_from_pressures  # (K, 3 loads, 3 chambers)
        out = np.empty(bending.shape + (3,))
        out[..., 0, :] = loads[:, 0] / self.axial_stiffness[:, None]  # dL = dF / k_a
        # [dbx, dby] = (dM/db)^-1 [dMx, dMy], the 2x2 inverse by its adjugate
        x_row, y_row = loads[:, 1], loads[:, 2]
        out[..., 1, :] = (dmy_dby / det)[..., None] * x_row - (cross / det)[..., None] * y_row
        out[..., 2, :] = (dmx_dbx / det)[..., None] * y_row - (cross / det)[..., None] * x_row
        return out

    def module(self, i: int) -> ChamberMap:
        """The map of module ``i`` alone: a ChamberMap with arrays of shape (1,) (and (1, 3)).

        ``module(i).pressures(s[None])[0]`` equals ``pressures(s_all)[i]`` for any s_all whose
        row i is s: the modules' maps do not couple.
        """
        k = self.rest_length.size
        if not (isinstance(i, (int, np.integer)) and 0 <= i < k):
            raise IndexError(f"module index {i!r}; this map has modules 0 .. {k - 1}")
        rows = {
            field.name: getattr(self, field.name)[i : i + 1]
            for field in dataclasses.fields(self)
            if isinstance(getattr(self, field.name), np.ndarray)
        }
        return dataclasses.replace(self, **rows)

    def to_json(self) -> dict:
        out = {}
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            out[field.name] = value.tolist() if isinstance(value, np.ndarray) else value
        return out

    @classmethod
    def from_json(cls, blob: dict) -> ChamberMap:
        kwargs = {}
        for field in dataclasses.fields(cls):
            if field.name not in blob:
                raise ValueError(f"calibration is missing the field {field.name!r}")
            value = blob[field.name]
            kwargs[field.name] = np.asarray(value, float) if isinstance(value, list) else value
        return cls(**kwargs)


def _settle(model: mujoco.MjModel, data: mujoco.MjData, ctrl: np.ndarray, seconds: float) -> None:
    mujoco.mj_resetData(model, data)
    data.ctrl[:] = ctrl
    mujoco.mj_step(model, data, nstep=int(round(seconds / model.opt.timestep)))
    if not np.isfinite(data.qpos).all() or data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
        raise RuntimeError(
            f"identification run went unstable at timestep {model.opt.timestep} s: "
            "the model is not stable enough to calibrate"
        )


def identify(
    model: mujoco.MjModel, *, settle_time: float | None = None, levels: int = 6
) -> ChamberMap:
    """Measure the static response of every module (gravity off) and fit the map.

    Runs 2 * ``levels`` static experiments of ``settle_time`` seconds each (None:
    ``SETTLE_TIME``, or ``LONG_ARM_SETTLE_TIME`` for three modules or more): all
    three chambers at equal pressure (pure elongation), and chamber 0 alone
    (bending). All modules are driven at once; without gravity their chambers
    do not interact.
    """
    layout = ArmLayout(model)
    if settle_time is None:
        settle_time = SETTLE_TIME if layout.n_modules <= 2 else LONG_ARM_SETTLE_TIME
    work = copy.deepcopy(model)
    work.opt.gravity[:] = 0.0
    data = mujoco.MjData(work)
    area, offset = layout.chamber_area, layout.chamber_offset
    fractions = np.linspace(0.0, 1.0, levels + 1)[1:]

    # elongation: L = L_rest + F / k_a, F = 3 A p
    forces, lengths = [], []
    _settle(work, data, np.zeros(work.nu), settle_time)
    rest = layout.module_lengths(data)
    for frac in fractions:
        pressure = frac * layout.max_pressure
        _settle(work, data, layout.ctrl_from_pressures(pressure), settle_time)
        forces.append((area * pressure).sum(axis=-1))
        lengths.append(layout.module_lengths(data))
    forces, lengths = np.array(forces), np.array(lengths)  # (levels, K)
    k_axial = np.empty(layout.n_modules)
    rms = {"axial_m": [], "bend_Nm": []}
    for i in range(layout.n_modules):
        design = np.stack([np.ones(levels), lengths[:, i] - rest[i]], axis=1)
        # F = k_a (L - L_rest), least squares through the origin
        k_axial[i] = np.linalg.lstsq(design[:, 1:], forces[:, i], rcond=None)[0][0]
        rms["axial_m"].append(
            float(np.sqrt(np.mean((lengths[:, i] - rest[i] - forces[:, i] / k_axial[i]) ** 2)))
        )

    # bending: chamber 0 alone, m = A d p0 (the moment about the bending axis)
    moments, betas = [], []
    for frac in fractions:
        pressure = np.zeros((layout.n_modules, 3))
        pressure[:, 0] = frac * layout.max_pressure[:, 0]
        _settle(work, data, layout.ctrl_from_pressures(pressure), settle_time)
        moments.append(area[:, 0] * offset[:, 0] * pressure[:, 0])
        betas.append(np.linalg.norm(layout.bending_states(data)[:, 1:], axis=-1))
    moments, betas = np.array(moments), np.array(betas)
    k_bend, k_bend3 = np.empty(layout.n_modules), np.empty(layout.n_modules)
    for i in range(layout.n_modules):
        design = np.stack([betas[:, i], betas[:, i] ** 3], axis=1)
        (k_bend[i], k_bend3[i]), *_ = np.linalg.lstsq(design, moments[:, i], rcond=None)
        rms["bend_Nm"].append(
            float(np.sqrt(np.mean((design @ [k_bend[i], k_bend3[i]] - moments[:, i]) ** 2)))
        )
    return ChamberMap(
        fingerprint=model_fingerprint(model),
        rest_length=rest,
        axial_stiffness=k_axial,
        bend_stiffness=k_bend,
        bend_stiffness3=k_bend3,
        chamber_area=area,
        chamber_offset=offset,
        chamber_angle=layout.chamber_angle,
        max_pressure=layout.max_pressure,
        max_bend=betas[-1],
        fit_rms=rms,
    )


def _cache_dir() -> pathlib.Path:
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(root) / "stiffflop"


def _read(path: pathlib.Path, *, missing_ok: bool) -> ChamberMap | None:
    """The map stored in ``path``, or None (with a warning naming the file) if it is unusable.

    A missing file is silent when ``missing_ok`` (a cache miss); a file that exists but cannot
    be read or parsed (truncated, hand-edited, a missing field) warns, so that a corrupt file
    costs an identification that the user can see and not a silent one every run.
    """
    try:
        return ChamberMap.from_json(json.loads(path.read_text()))
    except FileNotFoundError:
        if not missing_ok:
            warnings.warn(
                f"calibration file {path} does not exist; identifying the chamber map again",
                stacklevel=3,
            )
        return None
    except (OSError, ValueError, TypeError) as exc:  # JSONDecodeError is a ValueError
        warnings.warn(
            f"calibration file {path} is unreadable ({type(exc).__name__}: {exc}); "
            "identifying the chamber map again",
            stacklevel=3,
        )
        return None


def write_calibration(cmap: ChamberMap, path: pathlib.Path) -> None:
    """Write atomically (temp file + rename), so a kill never leaves half a file."""
    atomic_write_json(path, cmap.to_json())


def load_or_identify(model: mujoco.MjModel, *, cache: bool = True) -> ChamberMap:
    """The committed calibration if it matches ``model``, else the cache, else identify.

    Committed: ``models/stiffflop/calibration.json``, or the one in the shipped folder of the
    model's module count (``resources.calibration_json``).  The cache file is
    ``calibration-{fingerprint[:16]}.json``; an unreadable committed or cached file warns
    (naming it) and the map is identified again (and re-cached).
    """
    fingerprint = model_fingerprint(model)
    n_modules = ArmLayout(model).n_modules
    path = COMMITTED_CALIBRATION
    if n_modules != resources.DEFAULT_MODULES and n_modules in resources.shipped_module_counts():
        path = resources.calibration_json(n_modules)
    committed = _read(path, missing_ok=False)
    if committed is not None and committed.fingerprint == fingerprint:
        return committed
    cached_path = _cache_dir() / f"calibration-{fingerprint[:16]}.json"
    if cache:
        cached = _read(cached_path, missing_ok=True)
        if cached is not None and cached.fingerprint == fingerprint:
            return cached
        if cached is not None:  # a 16-hex-digit prefix collision, or a file copied by hand
            warnings.warn(
                f"calibration file {cached_path} belongs to another model (fingerprint "
                f"{cached.fingerprint[:16]}...); identifying the chamber map again",
                stacklevel=2,
            )
    cmap = identify(model)
    if cache:
        try:
            write_calibration(cmap, cached_path)
        except OSError:
            pass  # a read-only home is not an error: we just identify next time too
    return cmap

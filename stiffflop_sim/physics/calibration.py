"""The static chamber map: chamber pressures <-> a module's net axial force and bending moment.

The closed-form chamber map (the statics of three chambers of area A at radius d and
angles theta_k, 120 deg apart: the sums of their forces A p_k and of the moments of those
forces about the module axis) relates the three chamber pressures p_k of a module to its
net axial force and bending moment,

    F = A * sum_k p_k,        M = A * d * sum_k p_k [cos theta_k, sin theta_k],

and so, for a target force F and moment vector M,

    p_k = F / (3 A) + 2 (M_x cos theta_k + M_y sin theta_k) / (3 A d).

A pressurised chamber lengthens its own side, so the module bends *away* from
it: a bend towards alpha needs M = -m(beta) [cos alpha, sin alpha].

What beam theory cannot give exactly is the module's static response to F and M in the
discretised, geometrically non-linear chain (the links' finite rotations, and with spatial
chamber tendons moment arms that shrink as the links rotate). ``identify``
(``physics.identify``) measures it on the physics, gravity off, module by module, and fits

    L = L_rest + F / k_axial,        m(beta) = k_bend * beta + k_bend3 * beta^3.

The result is stored (``physics.calibration_files``): ``models/stiffflop/calibration.json`` for the
committed model (a test checks it against a fresh identification; it ships as package data,
``resources.CALIBRATION_JSON``), ``models/stiffflop_k{K}/calibration.json`` for the committed
K-module arms (``resources.calibration_json(K)``, written by ``stiffflop model --modules K``),
and a per-user cache (``$XDG_CACHE_HOME/stiffflop``) for any other model, keyed by
``layout.model_fingerprint``. A file that cannot be read gives a warning naming it, and the map
is identified again.

This module is the map alone (``ChamberMap``: the closed form, the pressures, the Jacobians).
Its identification is ``physics.identify`` and its files ``physics.calibration_files``
(``load_or_identify``, ``read_calibration``, ``write_calibration``, ``COMMITTED_CALIBRATION``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["ChamberMap"]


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
        """The map ``to_json`` wrote; ValueError naming the field for anything else: another
        set of fields, a fingerprint that is not 64 hex digits, arrays of other JSON types or
        shapes ((K,) per module, (K, 3) per chamber, K >= 1), non-finite values, stiffnesses,
        lengths, areas, offsets or pressures that are not > 0, or chambers whose map cannot be
        inverted."""
        if not isinstance(blob, dict):
            raise ValueError(f"calibration is a JSON {type(blob).__name__}, not an object")
        names = [field.name for field in dataclasses.fields(cls)]
        for name in names:
            if name not in blob:
                raise ValueError(f"calibration is missing the field {name!r}")
        unknown = sorted(set(blob) - set(names))
        if unknown:
            raise ValueError(f"calibration has unknown fields {unknown}")
        fingerprint = blob["fingerprint"]
        if not (
            isinstance(fingerprint, str)
            and len(fingerprint) == 64
            and all(c in "0123456789abcdef" for c in fingerprint)
        ):
            raise ValueError(f"'fingerprint' is {_short(fingerprint)}; expected 64 hex digits")
        kwargs = {"fingerprint": fingerprint}
        n_modules = None
        for name in (name for name in names if name not in ("fingerprint", "fit_rms")):
            array = _json_array(blob[name], name)
            shape = (array.shape[0],) if name in PER_MODULE else (array.shape[0], 3)
            if array.ndim != len(shape) or array.shape != shape or array.shape[0] < 1:
                expected = "(K,)" if name in PER_MODULE else "(K, 3)"
                raise ValueError(f"{name!r} has shape {array.shape}; expected {expected}, K >= 1")
            n_modules = array.shape[0] if n_modules is None else n_modules
            if array.shape[0] != n_modules:
                raise ValueError(f"{name!r} has {array.shape[0]} modules; the others {n_modules}")
            if name in POSITIVE and not np.all(array > 0):
                raise ValueError(f"{name!r} holds a value <= 0: {_short(array.tolist())}")
            kwargs[name] = array
        fit_rms = blob["fit_rms"]
        if not (
            isinstance(fit_rms, dict)
            and all(
                isinstance(v, list) and len(v) == n_modules and all(_is_finite(x) for x in v)
                for v in fit_rms.values()
            )
        ):
            raise ValueError(f"'fit_rms' must map names to lists of {n_modules} finite numbers")
        kwargs["fit_rms"] = fit_rms
        try:
            return cls(**kwargs)
        except np.linalg.LinAlgError as error:  # a ValueError: chambers that cannot be inverted
            raise ValueError(f"its chambers give a singular map ({error})") from None


# the fields of one value per module, (K,); the others but the fingerprint and fit_rms are per
# chamber, (K, 3); which must be > 0 (all but the cubic bend term and the chamber angles)
PER_MODULE = ("rest_length", "axial_stiffness", "bend_stiffness", "bend_stiffness3", "max_bend")
POSITIVE = (
    "rest_length",
    "axial_stiffness",
    "bend_stiffness",
    "max_bend",
    "chamber_area",
    "chamber_offset",
    "max_pressure",
)


def _is_finite(value) -> bool:
    """A JSON number (not a bool) that is a finite float."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return bool(np.isfinite(float(value)))
    except OverflowError:  # an integer beyond any float
        return False


def _json_array(value, name: str) -> np.ndarray:
    """A JSON list (of lists) of finite numbers as a float array; ValueError naming ``name``."""
    stack = [value]
    while stack:
        item = stack.pop()
        if isinstance(item, list):
            stack.extend(item)
        elif not _is_finite(item):
            raise ValueError(f"{name!r} holds {_short(item)}; expected finite numbers")
    if not isinstance(value, list):
        raise ValueError(f"{name!r} is {_short(value)}; expected a list")
    try:
        return np.array(value, dtype=float)
    except ValueError:  # ragged
        raise ValueError(f"{name!r} is not a rectangular list of numbers") from None


def _short(value, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."

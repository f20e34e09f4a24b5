"""The controller's gains (``CCController``, ``controller`` module docstring): the feedback law's
constants, their defaults per module count, and their allowed ranges."""

from __future__ import annotations

import dataclasses

import numpy as np

from stiffflop_sim.errors import UserInputError

__all__ = ["KI_TIP_BY_MODULES", "ControllerGains"]


# 1/s, the tip loop's integral gain per module count: 6/s tuned on the two-module arm, lower on
# three, whose slower bending modes 6/s sets oscillating (docs/constants.md#gains).
KI_TIP_BY_MODULES = {1: 6.0, 2: 6.0, 3: 1.5}


@dataclasses.dataclass(frozen=True)
class ControllerGains:
    """Feedback gains; tuned on the default model (see tests/probes/tip_error_thresholds.json)."""

    kp: float = 0.3  # proportional, on module state (dimensionless: units of the map)
    ki: float = 4.0  # 1/s, integral on module state
    kd: float = 0.04  # s, derivative on module state rate (active damping)
    antiwindup_time: float = 0.05  # s, back-calculation time constant
    rate_filter: float = 0.01  # s, time constant of the low-pass on measured rates
    ki_tip: float = 6.0  # 1/s, integral on the tip error through J^+
    tip_trim_length: float = 0.002  # m, bound on the tip loop's length correction
    tip_trim_bend: float = 0.1  # rad, bound on its bending correction
    ramp_time: float = 0.5  # s, minimum-jerk blend from the measured start into the target
    control_period: float = 0.005  # s: 200 Hz, a realistic pneumatic valve rate
    tip_damping: float = 0.05  # relative damping of the tip pseudo-inverse
    pressure_margin: float = 0.05  # fraction of p_max kept free at both ends for feedback
    velocity_feedforward: bool = True
    gravity_feedforward: bool = True
    lag_compensation: bool = True  # invert the chambers' pneumatic lag (module docstring)

    @classmethod
    def for_modules(cls, n_modules: int) -> ControllerGains:
        """The default gains for an arm of ``n_modules``: ``ki_tip`` from ``KI_TIP_BY_MODULES``.

        The other gains act per module and carry over; the tip loop closes around the whole
        chain, whose slower bending modes make 6/s oscillate on three modules.
        """
        return cls(ki_tip=KI_TIP_BY_MODULES.get(n_modules, KI_TIP_BY_MODULES[3]))

    def validate(self) -> None:
        """Raise ``UserInputError`` naming the first gain outside its allowed range."""
        names = (
            "kp",
            "ki",
            "kd",
            "ki_tip",
            "tip_damping",
            "tip_trim_length",
            "tip_trim_bend",
            "rate_filter",
            "ramp_time",
        )
        for name in names:
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise UserInputError(f"gain {name}={value} must be finite and >= 0")
        if not (np.isfinite(self.antiwindup_time) and self.antiwindup_time > 0):
            raise UserInputError(f"antiwindup_time={self.antiwindup_time} s must be > 0")
        if not (np.isfinite(self.control_period) and self.control_period > 0):
            raise UserInputError(f"control_period={self.control_period} s must be > 0")
        if not 0 <= self.pressure_margin < 0.5:
            raise UserInputError(f"pressure_margin={self.pressure_margin} must lie in [0, 0.5)")

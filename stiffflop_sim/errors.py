"""The two errors a user of the command line is meant to see as one line.

- ``UserInputError`` (a ``ValueError``): input that was checked and refused, a bad file,
  option, shape or value.  Its message names the value and what is allowed.
- ``SimulationUnstableError``: the physics diverged; ``record`` holds the steps up to then.

Everything else is an internal error and keeps its traceback (``stiffflop_sim.cli``).
"""

from __future__ import annotations

__all__ = ["InfeasibleTargetError", "SimulationUnstableError", "UserInputError", "shown"]


def shown(value) -> str:
    """``value`` as a message shows it: a numpy scalar or 0-d array as the plain number
    (``-1.0``, not ``np.float64(-1.0)`` or ``array(-1.)``), anything else as its repr."""
    if getattr(value, "ndim", None) == 0 and callable(getattr(value, "item", None)):
        value = value.item()
    return repr(value)


class UserInputError(ValueError):
    """Input that was checked and refused; the message names the value and what is allowed."""


class InfeasibleTargetError(UserInputError):
    """A target outside the workspace or the pressure limits, where that is an error
    (``strict=True``, or a projection that would move the tip too far)."""


class SimulationUnstableError(RuntimeError):
    """The physics diverged; ``record`` holds the steps up to that point (or None)."""

    def __init__(self, message: str, record=None, step: int = 0):
        super().__init__(message)
        self.record, self.step = record, step

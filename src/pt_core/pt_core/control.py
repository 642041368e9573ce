"""What every control law returns, and the actuator limit."""

from __future__ import annotations

from typing import NamedTuple, Protocol, Sequence

import numpy as np

from .validation import require_finite

__all__ = ["ControlOutput", "Controller", "saturate", "check_u_max", "check_state_length"]


class ControlOutput(NamedTuple):
    """One evaluation of a control law.

    Attributes
    ----------
    u : float
        Control after the actuator limit.
    phase : int
        One of :data:`pt_core.schedule.PHASE_NAMES`.
    mu : float
        Time-varying gain used (0 when no mu is involved).
    u_raw : float
        Control before the actuator limit.
    """

    u: float
    phase: int
    mu: float
    u_raw: float

    @property
    def saturated(self) -> bool:
        """True when the actuator limit changed u."""
        return self.u != self.u_raw


class Controller(Protocol):
    """Interface shared by the laws in :mod:`pt_core` (used by nodes and simulators)."""

    n: int

    def compute(self, t: float, x: Sequence[float]) -> ControlOutput:
        """Evaluate the law at time t for the state (or estimate) x."""

    def compute_batch(self, t: float, x: np.ndarray) -> np.ndarray:
        """Evaluate u for a batch of states, ``x`` of shape (n, N)."""


def saturate(u: float, u_max: float) -> float:
    """Clip u to [-u_max, u_max]; ``u_max <= 0`` means no limit."""
    if u_max > 0.0:
        if u > u_max:
            return u_max
        if u < -u_max:
            return -u_max
    return u


def check_u_max(u_max: float) -> float:
    """Validate the actuator limit ``u_max`` (finite; <= 0 disables it)."""
    v = require_finite("u_max", u_max)
    return v if v > 0.0 else 0.0


def check_state_length(x, n: int) -> None:
    """Raise ``ValueError`` unless the state (or a batch of shape (n, N)) has n entries.

    Some laws index x or zip it with their gains, so a wrong length would otherwise give an
    ``IndexError`` or, worse, a silently truncated sum.
    """
    m = len(x)
    if m != n:
        raise ValueError(f"x: must have length {n} (order n), got {m}")

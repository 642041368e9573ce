"""What every control law returns and declares, and the actuator limit."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping, NamedTuple, Protocol, Sequence

import numpy as np

from .params import ParamSpec

__all__ = ["ControlOutput", "Controller", "LawSpec", "U_MAX", "saturate", "check_u_max",
           "check_state_length"]

U_MAX = ParamSpec("u_max", "double", 0.0, "Actuator limit |u| <= u_max (0 = none).",
                  lo=0.0, hi=1e12)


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


@dataclass(frozen=True)
class LawSpec:
    """What :mod:`pt_core.registry` knows of one control law.

    Attributes
    ----------
    name : str
        Value of the controller's ``law`` parameter.
    summary : str
        One line for the ``law`` parameter's description and README.
    params : tuple of ParamSpec
        The law's own parameters (``ntv.*``); the controller declares them only when this
        law is selected.
    build : callable
        ``build(p) -> Controller`` from the controller's resolved parameters (the common
        ones, ``tp``, ``u_max``, ``guard.*``, and this law's).
    has_tp : callable
        ``has_tp(p) -> bool``: whether the law, so configured, converges at ``tp`` (False
        for the asymptotic laws: their figures of merit cover the whole run).
    min_order : int
        Smallest system order the law is defined for.
    """

    name: str
    summary: str
    params: tuple[ParamSpec, ...]
    build: Callable[[Mapping[str, Any]], "Controller"]
    has_tp: Callable[[Mapping[str, Any]], bool]
    min_order: int = 1


def saturate(u: float, u_max: float) -> float:
    """Clip u to [-u_max, u_max]; ``u_max <= 0`` means no limit."""
    if u_max > 0.0:
        if u > u_max:
            return u_max
        if u < -u_max:
            return -u_max
    return u


def check_u_max(u_max: float) -> float:
    """Validate the actuator limit ``u_max`` (:data:`U_MAX`: 0 disables it)."""
    return U_MAX.check(u_max)


def check_state_length(x, n: int) -> None:
    """Raise ``ValueError`` unless the state (or a batch of shape (n, N)) has n entries.

    Some laws index x or zip it with their gains, so a wrong length would otherwise give an
    ``IndexError`` or, worse, a silently truncated sum.
    """
    m = len(x)
    if m != n:
        raise ValueError(f"x: must have length {n} (order n), got {m}")

"""The law protocol: what every control law is, returns and declares, and the actuator limit.

A law of :mod:`pt_core.registry` is a :class:`Law` (its class, built from the controller's
parameters) described by a :class:`LawSpec` (its name, its parameters, whether it tracks a
reference and whether it has a tp, how to build it, examples of it for the tests).  The
nodes and the simulators call it through :class:`Controller`; a law that tracks a reference
also implements :class:`TrackingLaw`, which :class:`pt_core.reference.Tracking` runs on the
error.
"""

from __future__ import annotations

import math
import random
from dataclasses import KW_ONLY, dataclass
from typing import Any, Callable, Mapping, NamedTuple, Optional, Protocol, Sequence

import numpy as np

from .params import ParamSpec
from .schedule import PhaseSchedule

__all__ = ["ControlOutput", "Controller", "TrackingLaw", "Law", "LawSpec", "U_MAX", "saturate",
           "check_state_length", "log_uniform"]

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


#: ``_new_tuple(ControlOutput, (u, phase, mu, u_raw))`` is what the named tuple's generated
#: ``__new__`` does, at about half its cost: for the per-sample hot path.
_new_tuple = tuple.__new__


class Controller(Protocol):
    """What the nodes and the simulators call on a control law.

    Attributes
    ----------
    n : int
        System order: the length of x.
    u_max : float
        Actuator limit applied to every u (0 = none).
    schedule : PhaseSchedule or None
        The switch at tp and the guard of a law with a tp (its :class:`LawSpec`'s
        ``has_tp`` is true for its parameters), None otherwise.  The continuous simulation
        splits its integration at ``schedule.switch_time``, so that no step straddles the
        switch to the post-tp law.
    """

    n: int
    u_max: float
    schedule: Optional[PhaseSchedule]

    def compute(self, t: float, x: Sequence[float]) -> ControlOutput:
        """Evaluate the law at time t for the state (or estimate) x."""

    def compute_batch(self, t: float, x: np.ndarray) -> np.ndarray:
        """Evaluate u for a batch of states, ``x`` of shape (n, N)."""


class TrackingLaw(Controller, Protocol):
    """A law that tracks a reference r(t) for x1 (its :class:`LawSpec` has ``tracks=True``).

    :class:`pt_core.reference.Tracking` evaluates it on the error instead of the state,
    then applies ``u_max``.
    """

    def error_law(self, tau: float, e: Sequence[float], x: Sequence[float],
                  r_n: float) -> tuple[int, float, float]:
        """The law on the error of a reference, before the actuator limit.

        Parameters
        ----------
        tau : float
            Time since the current segment of the reference began: the law's time (mu =
            1/(tp - tau); the guard and the switch at tp count in tau).
        e : sequence of float
            The error e_i = x_i - r^(i-1), length n.
        x : sequence of float
            The state itself, for the terms that act on the plant (-a.x; a bound on
            |F(x, t)|).
        r_n : float
            r^(n), the reference's n-th derivative at this sample.

        Returns
        -------
        (int, float, float)
            Phase, mu and u_raw, the control for which the error obeys the law's
            regulation loop: for x_n' = a.x + u, u_raw = -a.x + r^(n) + (the law's
            regulating term on e, in tau).
        """


class Law:
    """Base class of the laws: the state check and the actuator limit, in one place.

    A law sets ``n`` (and ``schedule`` when it has a tp), calls
    ``super().__init__(u_max)`` and defines its control before the limit:

    * ``raw(t, x) -> (phase, mu, u_raw)`` for one state (length n, checked);
    * ``raw_batch(t, X) -> u_raw`` for states ``X`` of shape (n, N) (a float array, its
      length checked; numpy's overflow and invalid warnings are silenced: a huge state
      gives inf or nan as the scalar law does).

    :meth:`compute` and :meth:`compute_batch` apply ``u_max`` to them.

    Parameters
    ----------
    u_max : float
        Actuator limit (:data:`U_MAX`): |u| <= u_max, 0 = none.
    """

    n: int
    #: The switch at tp and the guard (:class:`PhaseSchedule`); None: no tp.
    schedule: Optional[PhaseSchedule] = None

    def __init__(self, u_max: float = 0.0) -> None:
        self.u_max = U_MAX.check(u_max)

    def raw(self, t: float, x: Sequence[float]) -> tuple[int, float, float]:
        raise NotImplementedError

    def raw_batch(self, t: float, x: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def compute(self, t: float, x: Sequence[float]) -> ControlOutput:
        """u at time t for the state (or estimate) x, with the actuator limit."""
        check_state_length(x, self.n)
        phase, mu, u_raw = self.raw(t, x)
        u = saturate(u_raw, self.u_max) if self.u_max > 0.0 else u_raw
        return _new_tuple(ControlOutput, (u, phase, mu, u_raw))

    @np.errstate(over="ignore", invalid="ignore")   # inf/nan as the scalar law gives
    def compute_batch(self, t: float, x: np.ndarray) -> np.ndarray:
        """Vectorised u for states ``x`` of shape (n, N), with the actuator limit."""
        x = np.asarray(x, dtype=float)
        check_state_length(x, self.n)
        u = self.raw_batch(t, x)
        return np.clip(u, -self.u_max, self.u_max) if self.u_max > 0.0 else u


def _never(p: Mapping[str, Any]) -> bool:
    return False


def _moderate(n: int) -> int:
    return 6


@dataclass(frozen=True)
class LawSpec:
    """What :mod:`pt_core.registry` knows of one control law.

    Attributes
    ----------
    name : str
        Value of the controller's ``law`` parameter.
    summary : str
        One line for the ``law`` parameter's description and docs/parameters.md.
    params : tuple of ParamSpec
        The law's own parameters, named ``<name>.*``; the controller declares them only
        when this law is selected.
    build : callable
        ``build(p) -> Law`` from the controller's resolved parameters (the common
        ones, ``tp``, ``u_max``, ``guard.*``, and this law's).
    example : callable
        ``example(n, rnd) -> dict``: values of the law's own parameters for order
        ``n >= min_order`` that ``build`` accepts with any ``tp``, ``u_max``, guard and
        ``system.a``, drawn with ``rnd`` (a :class:`random.Random`) over the range the law
        is meant for.  The fuzz and guard tests (``src/pt_core/test``) build the law from
        them.
    has_tp : callable
        ``has_tp(p) -> bool``: whether the law, so configured, converges at ``tp`` (then
        the built law's ``schedule`` is its :class:`PhaseSchedule`); False (the default)
        for the asymptotic laws: their figures of merit cover the whole run.
    tracks : bool
        Whether the law tracks a reference (``reference.*``, the ``reference`` topic): its
        class is a :class:`TrackingLaw`.  A reference given to a law that does not is
        refused (parameters) or dropped (topic samples).
    min_order : int
        Smallest system order the law is defined for.
    max_state_exponent : callable
        ``max_state_exponent(n) -> int``: u is finite for every state with
        |x_i| <= 10 ** max_state_exponent(n), at any time, for the parameters of
        ``example`` (the law's documented domain, which the fuzz test draws states from);
        6 by default.
    """

    name: str
    summary: str
    params: tuple[ParamSpec, ...]
    build: Callable[[Mapping[str, Any]], Law]
    _: KW_ONLY
    example: Callable[[int, random.Random], dict]
    has_tp: Callable[[Mapping[str, Any]], bool] = _never
    tracks: bool = False
    min_order: int = 1
    max_state_exponent: Callable[[int], int] = _moderate

    def make(self, p: Mapping[str, Any]) -> Law:
        """``build(p)``, checked against the protocol this spec declares.

        Raises
        ------
        ValueError
            From ``build``: a parameter that breaks its rule.
        TypeError
            When the built law lacks what the spec promises (``error_law`` for a law
            that tracks, a :class:`PhaseSchedule` for a law with a tp): a defect of the
            law's module, not of the parameters.
        """
        law = self.build(p)
        if self.tracks and not callable(getattr(law, "error_law", None)):
            raise TypeError(f"law {self.name!r}: its LawSpec says tracks=True but "
                            f"{type(law).__name__} has no error_law (pt_core.control."
                            f"TrackingLaw)")
        if self.has_tp(p) and not isinstance(getattr(law, "schedule", None), PhaseSchedule):
            raise TypeError(f"law {self.name!r}: has_tp is true for these parameters but "
                            f"{type(law).__name__}.schedule is not a PhaseSchedule")
        return law


def saturate(u: float, u_max: float) -> float:
    """Clip u to [-u_max, u_max]; ``u_max <= 0`` means no limit."""
    if u_max > 0.0:
        if u > u_max:
            return u_max
        if u < -u_max:
            return -u_max
    return u


def check_state_length(x, n: int) -> None:
    """Raise ``ValueError`` unless the state (or a batch of shape (n, N)) has n entries.

    Some laws index x or zip it with their gains, so a wrong length would otherwise give an
    ``IndexError`` or, worse, a silently truncated sum.
    """
    m = len(x)
    if m != n:
        raise ValueError(f"x: must have length {n} (order n), got {m}")


def log_uniform(rnd: random.Random, lo: float, hi: float) -> float:
    """A positive number spread evenly over the decades of [lo, hi] (for ``example``)."""
    return 10.0 ** rnd.uniform(math.log10(lo), math.log10(hi))

"""The control laws the controller can run, by the name of its ``law`` parameter.

Each law module declares a :class:`pt_core.control.LawSpec` (its name, its parameters with
their rules, whether it has a tp, how to build it from the controller's parameters); this
table is the only list of them.  Adding a law is a new module with its ``LAW``, its tests,
and one entry below (``docs/architecture.md``, "Adding a control law").
"""

from __future__ import annotations

from .baselines import LINEAR_LAW, SONG2017_LAW
from .control import LawSpec
from .ntv import LAW as NTV_LAW
from .smc import LAW as SMC_LAW

__all__ = ["LAWS", "law", "law_names"]

#: Every law, in the order docs/parameters.md lists them.
LAWS: dict[str, LawSpec] = {spec.name: spec for spec in (
    NTV_LAW,
    SMC_LAW,
    LINEAR_LAW,
    SONG2017_LAW,
)}


def law_names() -> tuple[str, ...]:
    """The allowed values of the ``law`` parameter."""
    return tuple(LAWS)


def law(name: str) -> LawSpec:
    """The :class:`LawSpec` of ``name``; ``ValueError`` naming the choices otherwise."""
    try:
        return LAWS[name]
    except KeyError:
        raise ValueError(f"law: must be one of {list(LAWS)}, got {name!r}") from None

"""Parameter rules: one :class:`ParamSpec` per parameter, checked in one place.

A spec holds a parameter's name, type, default, description and rule (range, choices,
array length).  The classes of pt_core validate their arguments with the spec of each
(``NTVStateFeedback`` calls ``K.check(k)``), the ROS nodes derive their
``ParameterDescriptor`` (shown by ``ros2 param describe``) from the same spec, and
:func:`resolve_params` checks a parameter file's values with it: the range a user is shown
is the range the class enforces.

Specs live beside the code they configure: the common ones here, the plant's in
:mod:`pt_core.plant`, the observer's in :mod:`pt_core.observer`, each law's in its module
(collected by :mod:`pt_core.registry`), and the nodes' loop settings in
:mod:`pt_core.nodes`, which also says which specs each node has.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from numbers import Integral, Real
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence, Union

__all__ = ["ParamSpec", "Length", "COMMON", "ORDER", "SYSTEM_A", "SYSTEM_C", "RATE_HZ",
           "LOCKSTEP", "doc_default", "zeros", "e1", "per_state", "markdown_table", "VALUE_TYPES"]

#: The types a parameter's value can have (those of a ROS 2 parameter that pt_control uses).
VALUE_TYPES = ("int", "double", "bool", "string", "double_array", "string_array")
Default = Any  # a value, or a callable of the order n giving it
#: Required length of an array: a number, or ``f(n)`` of the system order.
Length = Union[int, Callable[[int], int], None]


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name, type, default, description and rule.

    Attributes
    ----------
    name : str
        Dotted ROS parameter name.
    value_type : {"int", "double", "bool", "string", "double_array", "string_array"}
    default : value or callable
        Default value, or ``f(n)`` for order-dependent defaults.
    description : str
        Shown by ``ros2 param describe`` and in docs/parameters.md.
    read_only : bool
        Structural: cannot change after start-up.
    lo, hi : float, optional
        Bounds of a number (inclusive unless ``lo_open`` / ``hi_open``).
    lo_open, hi_open : bool
        Whether the bound itself is excluded (``ntv.k > 0``).
    choices : tuple of str
        Allowed values of a string parameter.
    length : int or callable, optional
        Required length of an array (``lambda n: n`` for one entry per state).
    length_text : str
        How the length rule reads in messages (``"order n"``).
    """

    name: str
    value_type: str
    default: Default
    description: str
    read_only: bool = False
    lo: Optional[float] = None
    hi: Optional[float] = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple = field(default_factory=tuple)
    length: Length = None
    length_text: str = ""

    def __post_init__(self) -> None:
        if self.value_type not in VALUE_TYPES:
            raise ValueError(f"{self.name}: unknown value type {self.value_type!r}")

    def default_for(self, n: int) -> Any:
        """The default value for a system of order n."""
        return self.default(n) if callable(self.default) else self.default

    # -- the rule ---------------------------------------------------------------------
    def range_text(self) -> str:
        """The range as written in messages and the docs: ``"(0, 1e+06]"``, ``"[1, 20]"``."""
        if self.lo is None and self.hi is None:
            return ""
        fmt = (lambda v: f"{int(v)}") if self.value_type == "int" else (lambda v: f"{v:g}")
        lo = "-inf" if self.lo is None else fmt(self.lo)
        hi = "inf" if self.hi is None else fmt(self.hi)
        return (f"{'(' if self.lo_open or self.lo is None else '['}{lo}, "
                f"{hi}{')' if self.hi_open or self.hi is None else ']'}")

    def rule_text(self) -> str:
        """The bounds as a sentence (``"must be > 0 and <= 1e+06"``, ``"must lie in [1, 20]"``)."""
        fmt = (lambda v: f"{int(v)}") if self.value_type == "int" else (lambda v: f"{v:g}")
        lo = hi = ""
        if self.lo is not None:
            lo = f"{'>' if self.lo_open else '>='} {fmt(self.lo)}"
        if self.hi is not None:
            hi = f"{'<' if self.hi_open else '<='} {fmt(self.hi)}"
        if lo and hi and not (self.lo_open or self.hi_open):
            return f"must lie in {self.range_text()}"
        return "must be " + " and ".join(t for t in (lo, hi) if t)

    def in_range(self, v: float) -> bool:
        """Whether the number ``v`` satisfies the bounds."""
        if self.lo is not None and (v <= self.lo if self.lo_open else v < self.lo):
            return False
        if self.hi is not None and (v >= self.hi if self.hi_open else v > self.hi):
            return False
        return True

    def required_length(self, n: Optional[int]) -> Optional[int]:
        """The array length the rule asks for at order n (None: any)."""
        if self.length is None or (callable(self.length) and n is None):
            return None
        return self.length(n) if callable(self.length) else int(self.length)

    def check(self, value: Any, n: Optional[int] = None, strict: bool = False,
              where: Optional[str] = None) -> Any:
        """Return ``value`` normalised, or raise ``ValueError`` naming the parameter and rule.

        Parameters
        ----------
        value
            The proposed value.
        n : int, optional
            System order, for array lengths that depend on it.
        strict : bool
            True for values from a parameter file or a ROS parameter service: the type
            must be exactly the declared one (a ROS parameter service rejects ``6`` for a
            double, so does this).  False for Python callers: any real number for a double, an
            integral
            number for an int, any iterable of reals for an array.
        where : str, optional
            Name used in the message (default: the parameter name).

        Returns
        -------
        bool, int, float, str, list of float or list of str
        """
        where = where or self.name
        v = self._typed(value, strict, where)
        if self.value_type in ("int", "double") and not self.in_range(v):
            raise ValueError(f"{where}: {self.rule_text()}, got {v!r}")
        if self.choices and v not in self.choices:
            raise ValueError(f"{where}: must be one of {list(self.choices)}, got {v!r}")
        if self.value_type in ("double_array", "string_array"):
            want = self.required_length(n)
            if want is not None and len(v) != want:
                text = f" ({self.length_text})" if self.length_text else ""
                raise ValueError(f"{where}: must have length {want}{text}, got {len(v)}")
        return v

    def _typed(self, value: Any, strict: bool, where: str) -> Any:
        k = self.value_type
        if k == "bool":
            if isinstance(value, bool):
                return value
        elif k == "string":
            if isinstance(value, str):
                return value
        elif k == "int":
            if isinstance(value, Integral) and not isinstance(value, bool):
                return int(value)
            if (not strict and isinstance(value, float) and value.is_integer()):
                return int(value)
        elif k == "string_array":
            if (not isinstance(value, (str, bytes, Mapping)) and isinstance(value, Iterable)):
                items = list(value)
                if all(isinstance(x, str) for x in items):
                    return items
        elif k == "double":
            if isinstance(value, float) or (not strict and isinstance(value, Real)
                                            and not isinstance(value, bool)):
                v = float(value)
                if not math.isfinite(v):
                    raise ValueError(f"{where}: must be finite, got {v!r}")
                return v
        else:
            vals = _as_list(value, strict)
            if vals is not None:
                if not all(math.isfinite(x) for x in vals):
                    raise ValueError(f"{where}: all entries must be finite, got {vals}")
                return vals
        hint = " (write doubles with a decimal point, e.g. 6.0)" \
            if k in ("double", "double_array") else ""
        raise ValueError(f"{where}: expected {k}, got {value!r}{hint}")


def _as_list(value: Any, strict: bool) -> Optional[list[float]]:
    """A list of floats from an array value, or None when it is not one."""
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Iterable):
        return None
    items = list(value)
    if strict:
        return [float(x) for x in items] if all(isinstance(x, float) for x in items) else None
    if all(isinstance(x, Real) and not isinstance(x, bool) for x in items):
        return [float(x) for x in items]
    return None


def doc_default(text: str):
    """Decorator: attach the docs text of an order-dependent default (``zeros(n)``)."""
    def wrap(fn):
        fn.doc = text
        return fn
    return wrap


@doc_default("zeros(n)")
def zeros(n: int) -> list[float]:
    """n zeros."""
    return [0.0] * n


@doc_default("[1, 0, ..., 0]")
def e1(n: int) -> list[float]:
    """The first unit vector of length n."""
    return [1.0] + [0.0] * (n - 1)


def per_state(n: int) -> int:
    """Length rule: one entry per state."""
    return n


#: Largest order accepted anywhere (the generated law's size grows like n^3).
ORDER_MAX = 20

ORDER = ParamSpec("order", "int", 3, "System order n (states x1..xn).", read_only=True,
                  lo=1, hi=ORDER_MAX)
SYSTEM_A = ParamSpec("system.a", "double_array", zeros,
                     "System vector a of eq. (1): x_n' = a.x + u + d (length n).",
                     read_only=True, length=per_state, length_text="order n")
SYSTEM_C = ParamSpec("system.c", "double_array", e1,
                     "Output vector c of eq. (1): y = c.x (length n).", read_only=True,
                     length=per_state, length_text="order n")
RATE_HZ = ParamSpec("rate_hz", "double", 1000.0, "Sample rate of the loop (Hz).",
                    read_only=True, lo=1.0, hi=100000.0)
LOCKSTEP = ParamSpec("lockstep", "bool", True,
                     "True: the plant advances one sample only when the control computed for "
                     "the current sample has arrived, and the observer and controller answer "
                     "each input sample (deterministic closed loop); False: real time, every "
                     "node works on its own rate_hz timer.", read_only=True)

#: Parameters every node has (the ``/**`` section of a parameter file).
COMMON: tuple[ParamSpec, ...] = (ORDER, SYSTEM_A, SYSTEM_C, RATE_HZ, LOCKSTEP)


def markdown_table(title: str, specs: Sequence[ParamSpec]) -> str:
    """A docs table of ``specs`` under a ``####`` heading (tools/update_parameters_doc.py)."""
    lines = [f"#### {title}", "", "| parameter | type | default | range / choices | ro | "
             "description |", "|---|---|---|---|---|---|"]
    for s in specs:
        default = s.default.doc if callable(s.default) else repr(s.default)
        rng = " \\| ".join(s.choices) if s.choices else s.range_text()
        desc = s.description.replace("|", "\\|")
        lines.append(f"| `{s.name}` | {s.value_type} | {default} | {rng} | "
                     f"{'yes' if s.read_only else ''} | {desc} |")
    return "\n".join(lines) + "\n"

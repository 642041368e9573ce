"""Parameter checks shared by every part of :mod:`pt_core`.

Every check raises :class:`ValueError` whose message starts with the parameter
name and states the rule that failed, e.g. ``"ntv.k: must be > order n = 3 when
r = 1 (Theorem 1, 2)), got 2.0"``.  The ROS nodes call the same functions from
their on-set-parameters callbacks and hand the message back as the rejection
reason, so a rule lives in exactly one place.
"""

from __future__ import annotations

import math
from typing import Iterable, Sequence

import numpy as np

__all__ = [
    "require_finite",
    "require_positive",
    "require_nonnegative",
    "require_int_range",
    "require_vector",
    "require_choice",
    "require_hurwitz",
    "hurwitz_roots",
    "routh_hurwitz",
]


def require_finite(name: str, value: float) -> float:
    """Return ``float(value)`` or raise if it is not a finite real number."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {v!r}")
    return v


def require_positive(name: str, value: float) -> float:
    """Return ``float(value)`` or raise unless it is finite and > 0."""
    v = require_finite(name, value)
    if not v > 0.0:
        raise ValueError(f"{name}: must be > 0, got {v!r}")
    return v


def require_nonnegative(name: str, value: float) -> float:
    """Return ``float(value)`` or raise unless it is finite and >= 0."""
    v = require_finite(name, value)
    if v < 0.0:
        raise ValueError(f"{name}: must be >= 0, got {v!r}")
    return v


def require_int_range(name: str, value: int, lo: int, hi: int | None = None) -> int:
    """Return ``int(value)`` or raise unless it is an integer in ``[lo, hi]``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise ValueError(f"{name}: must be an integer, got {value!r}")
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        rng = f"[{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise ValueError(f"{name}: must be an integer {rng}, got {v}")
    return v


def require_vector(name: str, value: Iterable[float], length: int | None = None,
                   min_length: int | None = None) -> np.ndarray:
    """Return ``value`` as a finite 1-D float array, checking its length.

    Parameters
    ----------
    name : str
        Parameter name used in the error message.
    value : iterable of float
        The values.
    length : int, optional
        Required exact length.
    min_length : int, optional
        Required minimum length.
    """
    try:
        arr = np.array(list(value), dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a list of real numbers, got {value!r}") from None
    if arr.ndim != 1:
        raise ValueError(f"{name}: must be a flat list of real numbers")
    if length is not None and arr.size != length:
        raise ValueError(f"{name}: must have length {length} (order n), got {arr.size}")
    if min_length is not None and arr.size < min_length:
        raise ValueError(f"{name}: must have at least {min_length} entries, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: all entries must be finite, got {arr.tolist()}")
    return arr


def require_choice(name: str, value: str, choices: Sequence[str]) -> str:
    """Return ``value`` or raise unless it is one of ``choices``."""
    if value not in choices:
        raise ValueError(f"{name}: must be one of {list(choices)}, got {value!r}")
    return value


def hurwitz_roots(coeffs: Sequence[float]) -> np.ndarray:
    """Roots of the monic polynomial ``s^m + c_1 s^(m-1) + ... + c_m``.

    Parameters
    ----------
    coeffs : sequence of float
        ``[c_1, ..., c_m]``, highest power first after the leading 1.
    """
    c = np.asarray(coeffs, dtype=float)
    if c.size == 0:
        return np.zeros(0)
    return np.roots(np.concatenate(([1.0], c)))


def require_hurwitz(name: str, coeffs: Sequence[float], what: str) -> np.ndarray:
    """Raise unless the monic polynomial with ``coeffs`` is Hurwitz.

    Parameters
    ----------
    name : str
        Parameter name used in the error message.
    coeffs : sequence of float
        ``[c_1, ..., c_m]`` of ``s^m + c_1 s^(m-1) + ... + c_m``.
    what : str
        Human description of the polynomial, printed in the message.

    Returns
    -------
    numpy.ndarray
        The coefficients as a float array.
    """
    c = require_vector(name, coeffs)
    if c.size and not routh_hurwitz(c):
        worst = float(np.max(hurwitz_roots(c).real))
        raise ValueError(
            f"{name}: {what} must be Hurwitz (all roots in the open left half-plane); "
            f"coefficients {c.tolist()} fail the Routh test (largest root real part "
            f"{worst:.6g})")
    return c


def routh_hurwitz(coeffs: Sequence[float]) -> bool:
    """Routh-Hurwitz test of ``s^m + c_1 s^(m-1) + ... + c_m`` (strict).

    Unlike a root computation it is exact on the stability boundary: a zero
    in the first column (roots on the imaginary axis, e.g. s^3+s^2+s+1)
    is reported as not Hurwitz.
    """
    c = [1.0] + [float(v) for v in coeffs]
    if any(v <= 0.0 for v in c):
        return False  # necessary condition: all coefficients positive
    rows = [c[0::2], c[1::2]]
    width = len(rows[0])
    rows[1] = rows[1] + [0.0] * (width - len(rows[1]))
    for _ in range(len(c) - 2):
        a, b = rows[-2], rows[-1]
        if b[0] <= 0.0:
            return False
        nxt = [(b[0] * a[j + 1] - a[0] * b[j + 1]) / b[0] for j in range(width - 1)] + [0.0]
        rows.append(nxt)
    return all(r[0] > 0.0 for r in rows[: len(c)])

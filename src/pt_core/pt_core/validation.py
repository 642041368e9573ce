"""The Hurwitz rule: whether a monic polynomial has all its roots in the open left half-plane.

Every other rule on a value is its parameter's :class:`pt_core.params.ParamSpec`; this one
involves the whole coefficient array (the observer's ``r``, the sliding-mode law's
``smc.l``), so the classes call :func:`require_hurwitz` after the spec's own check.  Its
``ValueError`` starts with the parameter name and states the rule, as a spec's does, and a
ROS node hands it back as the reason ``ros2 param set`` prints.
"""

from __future__ import annotations

import random
from typing import Sequence

import numpy as np

__all__ = ["require_hurwitz", "hurwitz_roots", "routh_hurwitz", "random_hurwitz"]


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
        ``[c_1, ..., c_m]`` of ``s^m + c_1 s^(m-1) + ... + c_m``, finite (checked by the
        parameter's spec).
    what : str
        Human description of the polynomial, printed in the message.

    Returns
    -------
    numpy.ndarray
        The coefficients as a float array.
    """
    c = np.array([float(v) for v in coeffs])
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


def random_hurwitz(rnd: random.Random, m: int) -> list[float]:
    """``[c_1, ..., c_m]`` of a Hurwitz polynomial with real roots drawn in [-10, -0.1]
    (for a law's :attr:`pt_core.control.LawSpec.example`).
    """
    if m == 0:
        return []
    roots = [rnd.uniform(0.1, 10.0) for _ in range(m)]
    return [float(c) for c in np.poly([-r for r in roots])[1:]]

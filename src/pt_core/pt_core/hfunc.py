"""The hyperbolic-tangent-like feedback function h(x) of eq. (2).

.. math::

    h(x) = \\frac{e^{a x} - e^{-b x}}{a e^{a x} + b e^{-b x}}, \\qquad 0 < b \\le a,

with range :math:`(-1/b, 1/a)` (Property 2) and derivative

.. math::

    h'(x) = \\frac{(a+b)^2 e^{(a-b)x}}{(a e^{a x} + b e^{-b x})^2}
          = (1 - a h)(1 + b h).

The second form, a Riccati equation in h, is what the Taylor-mode recursion of
:mod:`pt_core.jet` uses to propagate h through a time series.

Numerics: dividing numerator and denominator by the dominant exponential
gives, with c = a + b and ``e = exp(-c|x|)`` in [0, 1],

* x >= 0: ``h = -expm1(-c x) / (a + b e)``,  ``h' = c^2 e / (a + b e)^2``
* x <  0: ``h =  expm1( c x) / (a e + b)``,  ``h' = c^2 e / (a e + b)^2``

No intermediate exceeds max(1, c^2/min(a,b)^2) in magnitude, so there is no
overflow for any finite x (and h(+-inf) = 1/a, -1/b), no cancellation near
0 (``expm1``), and the sign of h is the sign of x.  For |x| < 1e-200 the
value is x itself (h(x) = x (1 + O(c x)) and c x < 1e-193 there): otherwise
``expm1(-c x)`` underflows for subnormal x and small a, b, giving h(x) = 0 for
x != 0.
"""

from __future__ import annotations

import functools
import math
from typing import Tuple

import numpy as np

from .params import ParamSpec

__all__ = ["check_h_params", "h_shape_specs", "h", "dh", "h_and_dh", "h_scalar"]

#: Smallest and largest a, b accepted (the range the stability tests cover).
H_PARAM_MIN = 1e-9
H_PARAM_MAX = 1e6

#: Below this |x|, h(x) = x to far better than double precision (c |x| < 1e-193).
_TINY = 1e-200


def h_shape_specs(prefix: str, what: str = "h (eq. 2)") -> tuple[ParamSpec, ParamSpec]:
    """The parameters ``<prefix>.h_a`` and ``<prefix>.h_b`` of a law's h, with their rule.

    Each lies in [:data:`H_PARAM_MIN`, :data:`H_PARAM_MAX`]; :func:`check_h_params` adds
    b <= a (Property 1).
    """
    return _h_specs(prefix, what)


@functools.lru_cache(maxsize=None)
def _h_specs(prefix: str, what: str) -> tuple[ParamSpec, ParamSpec]:
    return (ParamSpec(f"{prefix}.h_a", "double", 1.0, f"Shape a of {what}, 0 < b <= a.",
                      lo=H_PARAM_MIN, hi=H_PARAM_MAX),
            ParamSpec(f"{prefix}.h_b", "double", 1.0, f"Shape b of {what}, 0 < b <= a.",
                      lo=H_PARAM_MIN, hi=H_PARAM_MAX))


def check_h_params(a: float, b: float, prefix: str = "h") -> tuple[float, float]:
    """Validate the shape parameters of h (Property 1 needs 0 < b <= a).

    Parameters
    ----------
    a, b : float
        Shape parameters of eq. (2).
    prefix : str
        Parameter namespace for the error message (``"ntv"`` gives
        ``"ntv.h_b: ..."``).

    Raises
    ------
    ValueError
        Naming the parameter and the rule that failed.
    """
    spec_a, spec_b = _h_specs(prefix, "h (eq. 2)")
    b = spec_b.check(b)
    a = spec_a.check(a)
    if b > a:
        raise ValueError(
            f"{prefix}.h_b: must be <= {prefix}.h_a (Property 1 needs 0 < b <= a), "
            f"got b = {b!r} > a = {a!r}")
    return a, b


def h_scalar(x: float, a: float, b: float) -> Tuple[float, float]:
    """Return ``(h(x), h'(x))`` for a Python float, without numpy overhead.

    Parameters are not validated here (hot path); see :func:`check_h_params`.
    """
    c = a + b
    if x >= 0.0:
        e = math.exp(-c * x)
        den = a + b * e
        val = -math.expm1(-c * x) / den if x > _TINY else x
        return val, c * c * e / (den * den)
    e = math.exp(c * x)
    den = a * e + b
    val = math.expm1(c * x) / den if x < -_TINY else x
    return val, c * c * e / (den * den)


def h_and_dh(x, a: float, b: float):
    """Vectorised ``(h(x), h'(x))`` over numpy arrays (eq. 2 and its derivative).

    Parameters
    ----------
    x : array_like
        Arguments; any shape.
    a, b : float
        Shape parameters, ``0 < b <= a`` (not re-validated: hot path).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        h(x) and h'(x), same shape as ``x``.
    """
    x = np.asarray(x, dtype=float)
    c = a + b
    with np.errstate(over="ignore", invalid="ignore"):
        cx = -c * np.abs(x)
        e = np.exp(cx)
        em1 = np.expm1(cx)  # in [-1, 0]
        pos = x >= 0.0
        den = np.where(pos, a + b * e, a * e + b)
        val = np.where(pos, -em1, em1) / den
        val = np.where(np.abs(x) < _TINY, x, val)
        der = c * c * e / (den * den)
    return val, der


def h(x, a: float, b: float):
    """The hyperbolic-tangent-like function of eq. (2), vectorised.

    Parameters
    ----------
    x : array_like
        Arguments.
    a, b : float
        Shape parameters with ``0 < b <= a`` (validated).

    Returns
    -------
    numpy.ndarray or float
        h(x); a float for scalar input.
    """
    a, b = check_h_params(a, b)
    val = h_and_dh(x, a, b)[0]
    return float(val) if np.ndim(val) == 0 else val


def dh(x, a: float, b: float):
    """Derivative h'(x) = (1 - a h)(1 + b h) > 0 of eq. (2), vectorised."""
    a, b = check_h_params(a, b)
    val = h_and_dh(x, a, b)[1]
    return float(val) if np.ndim(val) == 0 else val

"""The gains g_1..g_n of the prescribed-time observer, eq. (30), in closed form.

The error of the observer (:mod:`pt_core.observer`) obeys ``e' = J e - g(t) e_1`` (eq. 31),
i.e. ``e_1^(n) + sum_q D^(n-q) (g_q e_1) = 0``.  The gains are chosen so that
``w = mu1^p e_1`` with ``mu1 = T / (T - t)`` and ``p = m0 + n`` solves the
constant-coefficient ODE ``w^(n) + r_1 w^(n-1) + ... + r_n w = 0``; with
``delta = 1 / (T - t)`` this gives

.. math::

    g_q(t) = \\sum_{j=0}^{q} r_{q-j} \\binom{n-q+j}{j} p^{\\underline{j}}
             \\delta^j, \\qquad r_0 = 1,

which equals the paper's recursion for ``g_i`` read with ``mu1^(i-j)`` and reproduces
Example 2 exactly.  Then ``e_1 ~ mu1^-p`` and ``e_i ~ mu1^-(p-i+1)``, so
``|e| <= c mu1^-(m0+1)`` (Lemma 2, with the decay exponent of ``docs/observer.md``, section
3).  ``r`` is validated with the sign under which Example 2 converges:
``s^n + r_1 s^(n-1) + ... + r_n`` must be Hurwitz, i.e. ``Lambda = J - r e_1^T`` is Hurwitz.
The derivation and its comparison with the printed recursion are in ``docs/observer.md``
(sections 3 and 4).
"""

from __future__ import annotations

import math
from typing import Iterable, List, Optional, Sequence, Tuple

import numpy as np

from .params import ORDER, ParamSpec, doc_default, per_state
from .validation import require_hurwitz

__all__ = ["MU1_MAX", "GAIN_MAX", "M0_MAX", "T_SPEC", "M0", "R", "check_gain_params",
           "gain_polynomials", "observer_gains", "frozen_rate_factor", "horner_rows",
           "delta_overflow_bound"]

#: Hard cap on ``mu1 = T / (T - t)`` used by the guarded gains: ``delta =
#: mu1 / T`` never exceeds ``MU1_MAX / T`` (nor the overflow bound below).
MU1_MAX: float = 1e12
#: Every guarded gain satisfies ``|g_q| <= GAIN_MAX`` (delta is capped so).
GAIN_MAX: float = 1e300
#: Upper bound accepted for ``m0`` (the gains are polynomials of degree m0 + n in delta).
M0_MAX: int = 100

T_SPEC = ParamSpec("T", "double", 4.0, "Observer's prescribed time T (s); must be <= tp.",
                   lo=0.0, lo_open=True, hi=1e9)
M0 = ParamSpec("m0", "int", 3, "Integer m0 >= 1 of Lemma 2 (decay mu1^-(m0+1)).",
               lo=1, hi=M0_MAX)
R = ParamSpec("r", "double_array", doc_default("(s+1)^n: [n, ..., 1]")(
    lambda n: [float(math.comb(n, i)) for i in range(1, n + 1)]),
    "r_1..r_n: s^n + r1 s^(n-1) + ... + rn must be Hurwitz (Lambda = J - r e1^T).",
    length=per_state, length_text="order n")
#: Time at which the raw gains are evaluated (any finite t < T).
_TIME = ParamSpec("t", "double", 0.0, "Time (s).")


def check_gain_params(n: int, T: Optional[float], m0: int,
                      r: Iterable[float]) -> Tuple[Optional[float], int, np.ndarray]:
    """``(T, m0, r)`` checked with their specs, r Hurwitz (``T`` None: not checked)."""
    T_v = T_SPEC.check(T) if T is not None else None
    m0_v = M0.check(m0)
    r_v = np.array(R.check(r, n))
    r_v = require_hurwitz("r", r_v,
                          "s^n + r1 s^(n-1) + ... + rn (observer matrix Lambda = J - r e1^T)")
    return T_v, m0_v, r_v


def _falling(p: int, j: int) -> float:
    """p (p-1) ... (p-j+1), the falling factorial, as a float."""
    out = 1.0
    for i in range(j):
        out *= float(p - i)
    return out


def gain_polynomials(n: int, m0: int, r: Iterable[float]) -> np.ndarray:
    """Coefficients of the gains as polynomials in ``delta = 1 / (T - t)``.

    .. math::

        g_q = \\sum_{j=0}^{q} P_{q-1, j} \\delta^j, \\qquad
        P_{q-1, j} = r_{q-j} \\binom{n-q+j}{j} p (p-1) \\cdots (p-j+1),

    with ``p = m0 + n`` and ``r_0 = 1`` (``P_{q-1, j} = 0`` for ``j > q``).
    Because ``delta = mu1 / T`` this is the paper's ``g_i(t, T)`` (eq. 30)
    with the recursion read as in ``docs/observer.md``, section 4.

    Parameters
    ----------
    n : int
        System order, >= 1.
    m0 : int
        Integer >= 1 (Lemma 2).
    r : array_like, shape (n,)
        ``[r_1, ..., r_n]``; ``s^n + r_1 s^(n-1) + ... + r_n`` must be Hurwitz.

    Returns
    -------
    numpy.ndarray, shape (n, n + 1)
        Row ``q - 1`` holds the coefficients of ``delta^0 .. delta^n`` in ``g_q``.
    """
    n = ORDER.check(n, where="n")
    _, m0, r_v = check_gain_params(n, None, m0, r)
    p = m0 + n
    rr = [1.0] + [float(v) for v in r_v]
    P = np.zeros((n, n + 1))
    for q in range(1, n + 1):
        for j in range(q + 1):
            P[q - 1, j] = rr[q - j] * float(math.comb(n - q + j, j)) * _falling(p, j)
    if not np.all(np.isfinite(P)):
        raise ValueError(f"m0: too large for order n = {n}: the gain coefficients "
                         f"(m0+n)(m0+n-1)... overflow, got {m0}")
    return P


def horner_rows(P: Sequence[Sequence[float]], delta: float) -> List[float]:
    """Evaluate each row of ``P`` (ascending powers) at ``delta`` by Horner."""
    out = []
    for q, row in enumerate(P):
        acc = row[q + 1]
        for j in range(q, -1, -1):
            acc = acc * delta + row[j]
        out.append(acc)
    return out


def observer_gains(t: float, n: int, T: float, m0: int, r: Iterable[float]) -> np.ndarray:
    """Raw prescribed-time gains ``g_1(t, T), ..., g_n(t, T)`` of eq. (30).

    No guard: valid for ``t < T`` only and unbounded as ``t -> T``.  Use
    :meth:`pt_core.observer.PrescribedTimeObserver.gains` for the guarded gains.

    Parameters
    ----------
    t : float
        Time, ``t < T`` (negative t is evaluated by the same formula).
    n : int
        System order.
    T : float
        Prescribed observer convergence time, > 0.
    m0 : int
        Integer >= 1.
    r : array_like, shape (n,)
        Hurwitz coefficients (see :func:`check_gain_params`).

    Returns
    -------
    numpy.ndarray, shape (n,)
        ``g_q = sum_j r_{q-j} C(n-q+j, j) p^(j falling) delta^j``,
        ``delta = 1 / (T - t) = mu1 / T``, ``p = m0 + n``.
    """
    T_v = T_SPEC.check(T)
    t_v = _TIME.check(t)
    if not t_v < T_v:
        raise ValueError(f"t: the raw gains need t < observer.T = {T_v!r}, got {t_v!r}")
    P = gain_polynomials(n, m0, r)
    delta = 1.0 / (T_v - t_v)
    return np.array(horner_rows(P.tolist(), delta))


def frozen_rate_factor(n: int, m0: int) -> float:
    """Largest zero ``x_max`` of the generalized Laguerre polynomial ``L_n^(m0)``.

    For large ``delta`` the frozen error matrix ``J - g e_1^T`` has the
    characteristic polynomial ``sum_j C(n, j) p^(j falling) delta^j s^(n-j)
    + O(delta^(n-1)) = n! delta^n L_n^(m0)(-s / delta) + ...``, so its
    eigenvalues are ``-delta x_k + O(1)`` with ``x_k`` the (real, positive)
    zeros of ``L_n^(m0)``.  The fastest frozen rate is ``x_max delta``; with the
    gains frozen at ``delta = 1 / freeze_before`` an RK4 step ``h`` needs
    ``h x_max / freeze_before`` well inside RK4's stability interval (2.78),
    e.g. ``freeze_before >= x_max * h`` (see ``docs/observer.md``).

    Parameters
    ----------
    n : int
        Order, >= 1.
    m0 : int
        Integer >= 1.

    Returns
    -------
    float
        ``x_max`` (e.g. 7.236 for n = 2, m0 = 3: ``p + sqrt(p)``, p = 5).
    """
    n = ORDER.check(n, where="n")
    m0 = M0.check(m0)
    p = m0 + n
    coeffs = [1.0] + [float(math.comb(n, j)) * _falling(p, j) for j in range(1, n + 1)]
    return float(np.max(np.abs(np.roots(coeffs))))


def delta_overflow_bound(P: np.ndarray) -> float:
    """Largest delta for which ``sum_j |P_qj| delta^j <= GAIN_MAX`` for every q
    (sufficient: each of the at most ``n + 1`` terms is <= GAIN_MAX / (n + 1)).
    """
    n = P.shape[0]
    share = GAIN_MAX / (n + 1)
    bound = math.inf
    for q in range(n):
        for j in range(1, q + 2):
            coef = abs(float(P[q, j]))
            if coef > 0.0:
                bound = min(bound, math.exp((math.log(share) - math.log(coef)) / j))
    return bound

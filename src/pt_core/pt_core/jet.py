"""Exact Taylor-mode evaluation of the recursion (7)-(8), compiled once per (n, r).

The auxiliary vectors of Theorem 1 are defined by (with J_n^T the down-shift)

.. math::

    z_1 = x_1,\\quad z_{i+1} = x_{i+1} + \\phi_i,\\qquad
    \\phi_i = z_{i-1} + \\dot\\phi_{i-1} + k\\mu^r h(z_i),\\quad
    \\phi_0 = z_0 = 0,

where :math:`\\dot\\phi_{i-1}` is the total time derivative along
:math:`\\dot x_j = x_{j+1}` (eq. 228 of Example 1).  Because
:math:`\\phi_i` depends on :math:`x_1..x_i` and t only, its derivatives up to
order n - i involve :math:`x_1..x_n` only — never u.

**Method.**  Treat every signal as a truncated Taylor series in the time
offset s around the evaluation instant (a "jet"):

* :math:`x_j(t+s) = \\sum_m x_{j+m} s^m / m!` (exact: :math:`x_j^{(m)} = x_{j+m}`);
* :math:`\\mu(t+s) = 1/(t_p - t - s) = \\sum_m \\mu^{m+1} s^m` (exact);
* :math:`w = h(z)` by the Riccati identity :math:`h' = 1 + (b-a) h - ab h^2`:
  :math:`w' = g z'` with :math:`g = 1 + (b-a) w - ab w^2`, i.e.
  :math:`(m+1) w_{m+1} = \\sum_{j \\le m} g_j (m-j+1) z_{m-j+1}`;
* products are Cauchy products, and d/ds shifts coefficients:
  :math:`(\\dot f)_m = (m+1) f_{m+1}`.

:math:`\\phi_i` is carried to degree n - i; every coefficient is an exact
function of (x, t) — there is no step size and no truncation error in the
quantities used (the degree-0 coefficients and :math:`\\dot\\phi_{n-1}`).

**Compilation.**  The recursion has a structure fixed by (n, r), so it is
recorded once as straight-line Python source (one assignment per scalar
operation, factorials and binomials folded into literals) and compiled with
:func:`compile`.  The same source runs on Python floats (``math``-based h,
fast single calls) or on numpy arrays (vectorised batch simulation).  The
operation count grows like n^3.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable, List, Optional

from .hfunc import h_and_dh, h_scalar

__all__ = ["ChainFunction", "chain_function", "chain_source"]

Jet = List[Optional[str]]  # coefficient names; None is an exact zero


class _Emitter:
    """Collects straight-line assignments and hands out fresh names."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self._count = 0

    def let(self, expr: str) -> str:
        self._count += 1
        name = f"v{self._count}"
        self.lines.append(f"    {name} = {expr}")
        return name


def _lit(c: float) -> str:
    return repr(float(c))


def _sum(terms: list[str]) -> Optional[str]:
    return " + ".join(terms) if terms else None


class _JetBuilder:
    """Jet operations that emit code instead of computing."""

    def __init__(self, em: _Emitter) -> None:
        self.em = em

    def add(self, a: Jet, b: Jet, deg: int) -> Jet:
        out: Jet = []
        for m in range(deg + 1):
            p = a[m] if m < len(a) else None
            q = b[m] if m < len(b) else None
            if p is None and q is None:
                out.append(None)
            elif p is None:
                out.append(q)
            elif q is None:
                out.append(p)
            else:
                out.append(self.em.let(f"{p} + {q}"))
        return out

    def mul(self, a: Jet, b: Jet, deg: int) -> Jet:
        out: Jet = []
        for m in range(deg + 1):
            terms = [f"{a[j]}*{b[m - j]}" for j in range(m + 1)
                     if j < len(a) and m - j < len(b) and a[j] is not None
                     and b[m - j] is not None]
            s = _sum(terms)
            out.append(self.em.let(s) if s is not None else None)
        return out

    def square_coeff(self, w: Jet, m: int) -> Optional[str]:
        terms = []
        for j in range((m + 1) // 2):
            if w[j] is not None and w[m - j] is not None:
                terms.append(f"2.0*{w[j]}*{w[m - j]}")
        if m % 2 == 0 and w[m // 2] is not None:
            terms.append(f"{w[m // 2]}*{w[m // 2]}")
        return _sum(terms)

    def deriv(self, a: Jet) -> Jet:
        out: Jet = []
        for m in range(len(a) - 1):
            c = a[m + 1]
            if c is None:
                out.append(None)
            elif m == 0:
                out.append(c)
            else:
                out.append(self.em.let(f"{_lit(m + 1)}*{c}"))
        return out

    def h_compose(self, z: Jet, deg: int, linear: bool) -> Jet:
        """Jet of h(z(s)) to degree ``deg`` via the Riccati recursion."""
        if linear:
            return list(z[:deg + 1])
        w0 = self.em.let(f"_hg({z[0]}, ha, hb)")
        w: Jet = [self.em.let(f"{w0}[0]")]
        g: Jet = [self.em.let(f"{w0}[1]")]
        for m in range(deg):
            terms = []
            for j in range(m + 1):
                zc = z[m - j + 1] if m - j + 1 < len(z) else None
                if g[j] is None or zc is None:
                    continue
                f = m - j + 1
                terms.append(f"{g[j]}*{zc}" if f == 1 else f"{g[j]}*{_lit(f)}*{zc}")
            s = _sum(terms)
            if s is None:
                w.append(None)
            elif m == 0:
                w.append(self.em.let(s))
            else:
                w.append(self.em.let(f"({s})*{_lit(1.0 / (m + 1))}"))
            if m + 1 <= deg - 1:  # g needed up to degree deg - 1
                sq = self.square_coeff(w, m + 1)
                parts = []
                if w[m + 1] is not None:
                    parts.append(f"bma*{w[m + 1]}")
                if sq is not None:
                    parts.append(f"- ab*({sq})")
                g.append(self.em.let(" ".join(parts)) if parts else None)
        return w


def chain_source(n: int, r: int, linear: bool = False) -> str:
    """Python source of the compiled recursion for order ``n`` and exponent ``r``.

    The generated function is ``chain(mu, x, k, ha, hb)`` with ``x`` a length-n
    sequence and returns ``(z, phi, dphi)``: the tuples
    :math:`(z_1..z_n)`, :math:`(\\phi_1..\\phi_n)` and the scalar
    :math:`\\dot\\phi_{n-1}` (0 for n = 1).  ``mu`` is ignored for r = 0.
    ``linear=True`` replaces h by the identity (the a, b -> 0 limit of
    Property 2), used to derive the linear baseline gains.
    """
    if n < 1:
        raise ValueError(f"order: must be >= 1, got {n}")
    if r not in (0, 1):
        raise ValueError(f"ntv.r: must be 0 or 1, got {r}")
    em = _Emitter()
    jb = _JetBuilder(em)
    xs = ", ".join(f"x{i}" for i in range(1, n + 1))
    header = ["def chain(mu, x, k, ha, hb):",
              f"    {xs}{',' if n == 1 else ''} = x",
              "    bma = hb - ha",
              "    ab = ha*hb"]
    # k mu^(m+1), the jet of k mu(t+s) (r = 1), or k (r = 0)
    if r == 1:
        km: Jet = [em.let("k*mu")]
        for _ in range(1, n):
            km.append(em.let(f"{km[-1]}*mu"))
    else:
        km = ["k"] + [None] * (n - 1)

    def x_jet(i: int, deg: int) -> Jet:
        return [f"x{i + m}" if m < 2 else em.let(f"x{i + m}*{_lit(1.0 / math.factorial(m))}")
                for m in range(deg + 1)]

    zs: list[str] = []
    phis: list[str] = []
    z = x_jet(1, n - 1)
    z_prev: Jet = []
    phi_prev: Jet = []
    dphi_last = "0.0"
    for i in range(1, n + 1):
        deg = n - i
        hz = jb.h_compose(z, deg, linear)
        gam = jb.mul(km, hz, deg)
        if i == 1:
            phi = gam
        else:
            dphi = jb.deriv(phi_prev)
            if i == n and dphi[0] is not None:
                dphi_last = dphi[0]
            phi = jb.add(jb.add(gam, z_prev, deg), dphi, deg)
        zs.append(z[0])
        phis.append(phi[0] if phi[0] is not None else "0.0")
        if i < n:
            z_prev = z
            z = jb.add(x_jet(i + 1, deg - 1), phi, deg - 1)
            phi_prev = phi
    ret = (f"    return ({', '.join(zs)},), ({', '.join(phis)},), {dphi_last}")
    return "\n".join(header + em.lines + [ret]) + "\n"


@dataclass(frozen=True)
class ChainFunction:
    """The compiled recursion for one (n, r): scalar and vectorised variants.

    Attributes
    ----------
    n, r : int
        Order and exponent of mu.
    scalar : callable
        ``scalar(mu, x, k, ha, hb) -> (z, phi, dphi)`` on Python floats.
    vector : callable
        Same on numpy arrays (broadcast over a batch axis).
    source : str
        The generated source (for inspection and tests).
    n_ops : int
        Number of generated assignments.
    """

    n: int
    r: int
    linear: bool
    scalar: Callable
    vector: Callable
    source: str
    n_ops: int


@functools.lru_cache(maxsize=None)
def chain_function(n: int, r: int, linear: bool = False) -> ChainFunction:
    """Compile (once, cached) the recursion (7)-(8) for order ``n`` and ``r``."""
    src = chain_source(n, r, linear)
    code = compile(src, f"<pt_core.jet chain n={n} r={r}{' linear' if linear else ''}>", "exec")
    ns_s: dict = {"_hg": h_scalar}
    ns_v: dict = {"_hg": h_and_dh}
    exec(code, ns_s)  # noqa: S102 - our own generated source
    exec(code, ns_v)  # noqa: S102
    return ChainFunction(n=n, r=r, linear=linear, scalar=ns_s["chain"], vector=ns_v["chain"],
                         source=src, n_ops=src.count("\n    v"))

"""The sympy reference of the law benchmark: phi_n of Theorem 1 derived "the obvious way".

phi_n is derived symbolically from the recursion of Theorem 1 and turned into a function
with :func:`sympy.lambdify`; :func:`bench_sympy` times it against pt_core's law and
checks that both agree at the benchmark point.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Dict, Tuple

from _law_cases import AGREE_RTOL, H_A, H_B, T_EVAL, TP, bench_state, gain
from _timing import paired_ratio, time_per_call


def sympy_phi(n: int):
    """phi_n of Theorem 1 derived symbolically, the obvious way.

    phi_1 = k/(tp - t) h(x1); z_1 = x1, z_i = x_i + phi_{i-1};
    phi_i = z_{i-1} + D(phi_{i-1}) + k/(tp - t) h(z_i), with D the total time
    derivative along x_j' = x_{j+1} and
    h(x) = (e^{ax} - e^{-bx}) / (a e^{ax} + b e^{-bx}).

    Returns
    -------
    (list, sympy.Expr)
        The argument symbols ``[x1..xn, t, k, a, b, tp]`` and phi_n.
    """
    import sympy as sp
    xs = sp.symbols(f"x1:{n + 1}")
    t, k, a, b, tp = sp.symbols("t k a b tp")

    def h(z):
        return (sp.exp(a * z) - sp.exp(-b * z)) / (a * sp.exp(a * z) + b * sp.exp(-b * z))

    def D(f):
        return sp.diff(f, t) + sum(sp.diff(f, xs[j]) * xs[j + 1] for j in range(n - 1))

    gain_t = k / (tp - t)
    z = xs[0]
    phi = gain_t * h(z)
    for i in range(2, n + 1):
        z_prev, z = z, xs[i - 1] + phi
        phi = z_prev + D(phi) + gain_t * h(z)
    return list(xs) + [t, k, a, b, tp], phi


def bench_sympy(n: int, ours: Tuple[Callable, tuple], chain: Tuple[Callable, tuple],
                ours_phi: float, rounds: int, round_s: float,
                with_default: bool) -> Dict[str, Any]:
    """Generate, time and check the sympy reference of order n.

    The reference is lambdified with ``modules="math"`` (the fastest variant
    for scalar calls) and, if ``with_default``, also with sympy's default
    modules (numpy/scipy); the ratios use the faster of the two.  ``ratio``
    compares the complete law (:meth:`NTVStateFeedback.compute`, phase logic
    and ``ControlOutput`` included) with the bare reference expression, the
    strict comparison the target is judged on; ``ratio_chain`` compares the
    compiled recursion alone (which also returns all z_i, phi_i and
    dphi_{n-1}).

    Parameters
    ----------
    n : int
        Order.
    ours, chain : (callable, tuple)
        Our law (``NTVStateFeedback.compute``) and compiled recursion, with
        their arguments at the benchmark point; each is timed in rounds
        interleaved with the reference (:func:`paired_ratio`).
    ours_phi : float
        Our phi_n at the benchmark point.
    rounds, round_s :
        As in :func:`time_per_call`.
    with_default : bool
        Also lambdify with the default modules.

    Returns
    -------
    dict
        Generation times, times per call, ratios and the relative difference.

    Raises
    ------
    AssertionError
        If ours and the reference differ by more than ``AGREE_RTOL`` (relative).
    """
    import sympy as sp
    t0 = time.perf_counter()
    syms, phi = sympy_phi(n)
    t_derive = time.perf_counter() - t0
    args = bench_state(n) + (T_EVAL, gain(n), H_A, H_B, TP)
    out: Dict[str, Any] = {"n": n, "derive_s": t_derive, "variants": {}}
    variants = [("math", ["math"])] + ([("default", None)] if with_default else [])
    for name, modules in variants:
        t0 = time.perf_counter()
        f = sp.lambdify(syms, phi, modules=modules) if modules else sp.lambdify(syms, phi)
        t_lamb = time.perf_counter() - t0
        val = float(f(*args))
        rel = abs(val - ours_phi) / max(abs(val), 1e-300)
        assert rel < AGREE_RTOL, (f"sympy reference ({name}) and pt_core disagree at n = {n}: "
                                  f"phi_n = {val!r} vs {ours_phi!r} (rel. diff {rel:.3g})")
        tm = time_per_call(f, args, rounds, round_s)
        out["variants"][name] = {"lambdify_s": t_lamb, "us": tm["us"], "us_min": tm["us_min"],
                                 "calls": tm["calls"], "phi_n": val, "rel_diff": rel, "_f": f}
    best = min(out["variants"], key=lambda v: out["variants"][v]["us"])
    for name, v in out["variants"].items():
        if name != best:
            v.pop("_f")
    out["reference"] = best
    out["generation_s"] = t_derive + out["variants"]["math"]["lambdify_s"]
    f_ref = out["variants"][best].pop("_f")
    pr = paired_ratio(ours[0], ours[1], f_ref, args, 3 * rounds, round_s)
    pc = paired_ratio(chain[0], chain[1], f_ref, args, 3 * rounds, round_s)
    out["ours_us"] = pr["a_us"]
    out["chain_us"] = pc["a_us"]
    out["sympy_us"] = pr["b_us"]
    out["ratio"] = pr["ratio"]
    out["ratio_chain"] = pc["ratio"]
    out["rel_diff"] = max(v["rel_diff"] for v in out["variants"].values())
    return out

"""The compiled recursion (7)-(8) of Theorem 1 (pt_core.jet) is exact.

Two independent references:

* sympy: the recursion written out symbolically, phi_i-dot as the total
  derivative sum_j (d phi/d x_j) x_{j+1} + d phi/d t (eq. 228), n = 2..4;
* mpmath (conftest ``MPReference``): nested high-precision central differences
  along the exact polynomial flow of the chain, n = 2..6 (and 8).

Plus the closed-loop identity (10): along the true closed loop,
dz/dt = (J - J^T) z - k mu^r H(z).
"""

from __future__ import annotations

import functools
import math
import time

import mpmath as mp
import numpy as np
import pytest
import sympy as sp

from pt_core.hfunc import h_scalar
from pt_core.jet import chain_function, chain_source
from pt_core.ntv import NTVStateFeedback, ntv_auxiliary


# Round-off of the double-precision recursion against the exact references, relative to
# the largest entry of each vector; it depends on the random case, so each bound is within
# 10x of the largest value measured over the suite's seed and seeds 1-8.
#: against the sympy total derivatives (n <= 4): measured 5.9e-16, at most 4.6e-15
RTOL_SYMPY = 2e-14
#: against mpmath's nested differences (n <= 6): measured 1.4e-14, at most 1.4e-13
RTOL_MPMATH = 5e-13


def _random_case(rng, n, r, near_tp=False):
    """Random (k, a, b, tp, t, x) with a != b (b < a), t inside [0, tp)."""
    k = float(rng.uniform(n + 0.5, 3 * n))
    a = float(rng.uniform(0.3, 2.0))
    b = float(rng.uniform(0.1, 0.9)) * a
    tp = float(rng.uniform(1.0, 6.0))
    t = float(rng.uniform(0.95, 0.99) * tp if near_tp else rng.uniform(0.0, 0.8) * tp)
    x = rng.uniform(-2.0, 2.0, n) * 10.0 ** rng.uniform(-1, 0.5, n)
    return k, a, b, tp, t, x


def _rel(u, v):
    v = mp.mpf(v)
    scale = max(abs(v), mp.mpf("1e-300"))
    return float(abs(mp.mpf(u) - v) / scale)


def _assert_close(chain_out, ref_out, rtol, what=""):
    (z, phi, dphi), (zr, phir, dphir) = chain_out, ref_out
    # relative to the largest entry of each vector, so that a near-zero entry is not
    # judged by its own (cancelled) magnitude
    zs = max(abs(v) for v in zr)
    ps = max(abs(v) for v in phir)
    for i, (u, v) in enumerate(zip(z, zr)):
        assert abs(mp.mpf(u) - v) <= rtol * zs, (what, "z", i + 1, u, v)
    for i, (u, v) in enumerate(zip(phi, phir)):
        assert abs(mp.mpf(u) - v) <= rtol * ps, (what, "phi", i + 1, u, v)
    assert _rel(dphi, dphir) <= rtol or abs(mp.mpf(dphi) - dphir) <= rtol * ps, (
        what, "dphi", dphi, dphir)


# --------------------------------------------------------------------------- sympy

def _mp_eval(expr, env, cache):
    """Evaluate a sympy expression tree in mpmath, sharing common subtrees."""
    hit = cache.get(expr)
    if hit is not None:
        return hit
    if expr.is_Symbol:
        v = env[expr]
    elif expr.is_Integer:
        v = mp.mpf(int(expr))
    elif expr.is_Rational:
        v = mp.mpf(int(expr.p)) / int(expr.q)
    elif expr.is_Add:
        v = mp.fsum(_mp_eval(e, env, cache) for e in expr.args)
    elif expr.is_Mul:
        v = mp.fprod(_mp_eval(e, env, cache) for e in expr.args)
    elif expr.is_Pow:
        v = _mp_eval(expr.args[0], env, cache) ** _mp_eval(expr.args[1], env, cache)
    elif isinstance(expr, sp.exp):
        v = mp.exp(_mp_eval(expr.args[0], env, cache))
    else:  # pragma: no cover - the recursion only produces the above
        raise TypeError(f"unexpected node {type(expr)}")
    cache[expr] = v
    return v


@functools.lru_cache(maxsize=None)
def _sympy_chain_exprs(n: int, r: int):
    xs = sp.symbols(f"x1:{n + 1}", real=True)
    t, k, a, b, tp = sp.symbols("t k a b t_p", real=True)
    mu = 1 / (tp - t)

    def h(v):  # eq. (2) verbatim
        return (sp.exp(a * v) - sp.exp(-b * v)) / (a * sp.exp(a * v) + b * sp.exp(-b * v))

    def D(f):  # total derivative along x_j' = x_{j+1} (eq. 228)
        return sp.diff(f, t) + sum(sp.diff(f, xs[j]) * xs[j + 1] for j in range(n - 1))

    gain = k * mu ** r
    zs = [xs[0]]
    phis = [gain * h(xs[0])]
    for i in range(2, n + 1):
        z = xs[i - 1] + phis[-1]
        phis.append(zs[-1] + D(phis[-1]) + gain * h(z))
        zs.append(z)
    dphi = D(phis[n - 2])
    return (tuple(xs) + (t, k, a, b, tp)), zs, phis, dphi


def _sympy_chain(n: int, r: int):
    """f(x, t, k, a, b, tp) -> (z, phi, dphi) from the symbolic recursion, in mpmath."""
    syms, zs, phis, dphi = _sympy_chain_exprs(n, r)

    def f(x, t, k, a, b, tp):
        env = dict(zip(syms, list(x) + [t, k, a, b, tp]))
        cache: dict = {}
        return ([_mp_eval(e, env, cache) for e in zs], [_mp_eval(e, env, cache) for e in phis],
                _mp_eval(dphi, env, cache))
    return f


@pytest.mark.parametrize("n", [2, 3, 4])
@pytest.mark.parametrize("r", [0, 1])
def test_matches_sympy_total_derivatives(n, r, seed):
    f = _sympy_chain(n, r)
    rng = np.random.default_rng(seed + 10 * n + r)
    for near in (False, True):
        k, a, b, tp, t, x = _random_case(rng, n, r, near_tp=near)
        with mp.workdps(50):
            ref = f([mp.mpf(v) for v in x], mp.mpf(t), mp.mpf(k), mp.mpf(a), mp.mpf(b),
                    mp.mpf(tp))
        out = chain_function(n, r).scalar(1.0 / (tp - t), tuple(x), k, a, b)
        _assert_close(out, ref, RTOL_SYMPY, what=(n, r, near))


def test_sympy_reference_detects_a_wrong_recursion(seed):
    """The comparison is sharp: dropping the mu-derivative term of phi_1-dot is caught."""
    f = _sympy_chain(2, 1)
    rng = np.random.default_rng(seed)
    k, a, b, tp, t, x = _random_case(rng, 2, 1)
    mu = 1.0 / (tp - t)
    _, phi, dphi = chain_function(2, 1).scalar(mu, tuple(x), k, a, b)
    with mp.workdps(50):
        _, _, dref = f([mp.mpf(v) for v in x], mp.mpf(t), mp.mpf(k), mp.mpf(a), mp.mpf(b),
                       mp.mpf(tp))
    wrong = dphi - k * mu * mu * h_scalar(x[0], a, b)[0]  # partial wrt x only
    assert _rel(dphi, dref) < 4e-15     # measured 3.6e-16, at most 4.4e-16 over seeds 1-8
    assert _rel(wrong, dref) > 3e-3     # measured 0.23, at least 0.032 over seeds 1-8


# --------------------------------------------------------------------------- mpmath

@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
@pytest.mark.parametrize("r", [0, 1])
def test_matches_mpmath_nested_differences(n, r, mp_ref, seed):
    rng = np.random.default_rng(seed + 100 * n + r)
    for near in (False, True):
        k, a, b, tp, t, x = _random_case(rng, n, r, near_tp=near)
        ref = mp_ref(n, r, k, a, b, tp).evaluate(t, x.tolist())
        out = chain_function(n, r).scalar(1.0 / (tp - t), tuple(x), k, a, b)
        _assert_close(out, ref, RTOL_MPMATH, what=(n, r, near))
        vout = chain_function(n, r).vector(1.0 / (tp - t), x.reshape(n, 1), k, a, b)
        _assert_close(tuple(tuple(float(np.asarray(v).ravel()[0]) for v in part)
                            for part in vout[:2]) + (float(np.asarray(vout[2]).ravel()[0]),),
                      ref, RTOL_MPMATH, what=("vector", n, r, near))


def test_matches_mpmath_order8_equal_shape(mp_ref, seed):
    """A higher order and a = b (odd h) at one point."""
    rng = np.random.default_rng(seed + 8)
    n, r = 8, 1
    k, a, _, tp, t, x = _random_case(rng, n, r)
    ref = mp_ref(n, r, k, a, a, tp).evaluate(t, x.tolist())
    out = chain_function(n, r).scalar(1.0 / (tp - t), tuple(x), k, a, a)
    # measured 4.1e-16, at most 6.2e-15 over seeds 1-8
    _assert_close(out, ref, 3e-14, what="n=8")


def test_order_one_and_example1_closed_forms(seed):
    """n = 1: phi_1 = k mu^r h(x1); n = 3: the explicit formulas (228) of Example 1."""
    rng = np.random.default_rng(seed)
    k, a, b, tp, t, x = _random_case(rng, 3, 1)
    mu = 1.0 / (tp - t)
    z, phi, dphi = chain_function(1, 1).scalar(mu, (x[0],), k, a, b)
    assert z == (x[0],) and dphi == 0.0
    # the compiled chain against the hand-written formulas: measured identical (seeds 1-8:
    # at most 1.3e-16)
    assert phi[0] == pytest.approx(k * mu * h_scalar(x[0], a, b)[0], rel=1e-15)

    z, phi, dphi = chain_function(3, 1).scalar(mu, tuple(x), k, a, b)
    h1, d1 = h_scalar(x[0], a, b)
    phi1 = k * mu * h1
    dphi1 = k * mu * d1 * x[1] + k * mu * mu * h1          # d/dt (k mu h(x1)), mu' = mu^2
    z2 = x[1] + phi1
    h2, d2 = h_scalar(z2, a, b)
    phi2 = k * mu * h2 + x[0] + dphi1
    z3 = x[2] + phi2
    assert z[0] == x[0]
    assert z[1] == pytest.approx(z2, rel=1e-15)
    assert z[2] == pytest.approx(z3, rel=1e-15)
    assert phi[0] == pytest.approx(phi1, rel=1e-15)
    assert phi[1] == pytest.approx(phi2, rel=1e-15)
    # u_PT-GUAS = -z2 - phi2-dot - k mu h(z3) (Example 1) equals -phi_3
    assert -phi[2] == pytest.approx(-z2 - dphi - k * mu * h_scalar(z3, a, b)[0], rel=1e-15)


# --------------------------------------------------------------------------- eq. (10)

def _skew(n):
    J = np.eye(n, k=1)
    return J - J.T


@pytest.mark.parametrize("n", [2, 3, 4, 5])
@pytest.mark.parametrize("r", [0, 1])
def test_closed_loop_identity_eq10(n, r, mp_ref, seed):
    """Along the closed loop (u from NTVStateFeedback, a != 0):
    dz/dt = (J - J^T) z - k mu^r H(z).

    dz/dt is the mpmath derivative of z(t + s, x + s f(x, u)) at s = 0 (the first-order
    Taylor term of the exact solution through x), f the plant vector field.
    """
    rng = np.random.default_rng(seed + 1000 * n + r)
    k, ha, hb, tp, t, x = _random_case(rng, n, r)
    asys = rng.uniform(-1.0, 1.0, n)
    law = NTVStateFeedback(n, asys, k, ha, hb, r=r, tp=tp)
    u = law.compute(t, tuple(x)).u
    f = np.append(x[1:], asys @ x + u)
    ref = mp_ref(n, r, k, ha, hb, tp)
    with mp.workdps(ref.dps):
        s = mp.mpf("1e-15")

        def z_at(sig):
            xs = [mp.mpf(xi) + sig * mp.mpf(fi) for xi, fi in zip(x, f)]
            return ref.evaluate(mp.mpf(t) + sig, [mp.nstr(v, 60) for v in xs])[0]

        zp, zm = z_at(s), z_at(-s)
        dz = [(p - m) / (2 * s) for p, m in zip(zp, zm)]
        z0 = ref.evaluate(t, x.tolist())[0]
    gain = k / (tp - t) if r == 1 else k
    rhs = _skew(n) @ np.array([float(v) for v in z0]) - gain * np.array(
        [h_scalar(float(v), ha, hb)[0] for v in z0])
    scale = max(1.0, float(max(abs(v) for v in dz)))
    # u is a double, so the identity holds to double round-off of u: measured 1.2e-15 scale,
    # at most 3.5e-14 scale over seeds 1-8
    np.testing.assert_allclose([float(v) for v in dz], rhs, rtol=0, atol=2e-13 * scale)


def test_closed_loop_identity_along_simulated_solution(make_cfg):
    """Same identity along a Radau solution of Example 1's loop (a = b = 1, k = 6, tp = 6),
    z(t) from the compiled recursion and dz/dt by central differences of the solution.
    """
    from pt_core.simulate import simulate_continuous
    n, k, tp = 3, 6.0, 6.0
    cfg = make_cfg(n, [-1.0, 0.0, 1.0], {"law": "ntv", "tp": tp, "ntv.k": k,
                                         "guard.freeze_before": 0.0})
    dt = 1e-4
    centres = np.array([0.5, 2.0, 4.0, 5.5])
    te = np.sort(np.concatenate([centres - dt, centres, centres + dt]))
    tr = simulate_continuous(cfg, te[-1], t_eval=te, rtol=1e-12, atol=1e-14)
    cf = chain_function(n, 1)
    Z = np.array([cf.scalar(1.0 / (tp - ti), tuple(xi), k, 1.0, 1.0)[0]
                  for ti, xi in zip(tr.t, tr.x)])
    for j in range(len(centres)):
        i = 3 * j + 1
        dz = (Z[i + 1] - Z[i - 1]) / (2 * dt)
        mu = 1.0 / (tp - tr.t[i])
        rhs = _skew(n) @ Z[i] - k * mu * np.tanh(Z[i])
        scale = max(np.max(np.abs(rhs)), 1e-3)
        # central differences (dt = 1e-4) of a Radau solution: measured at most 1.2e-8 scale
        np.testing.assert_allclose(dz, rhs, rtol=0, atol=1e-7 * scale)


# --------------------------------------------------------------------------- structure

@pytest.mark.parametrize("n", list(range(1, 11)))
def test_scalar_and_vector_agree(n, seed):
    rng = np.random.default_rng(seed + n)
    k, a, b, tp, t, _ = _random_case(rng, n, 1)
    X = rng.normal(size=(n, 7)) * 3.0
    mu = 1.0 / (tp - t)
    for r in (0, 1):
        cf = chain_function(n, r)
        zv, pv, dv = cf.vector(mu, X, k, a, b)
        # numpy's and math's exp, and the operations' order, differ: round-off amplified by
        # the recursion's cancellations.  Measured 2.0e-15 (z, phi, dphi, relative to
        # max(1, |value|)) at the suite's seed; over seeds 1-8 at most 5.0e-13 (z), 4.3e-12
        # (phi), 4.0e-12 (dphi).
        for j in range(X.shape[1]):
            zs, ps, ds = cf.scalar(mu, tuple(X[:, j]), k, a, b)
            np.testing.assert_allclose([np.asarray(v)[j] for v in zv], zs, rtol=2e-12, atol=2e-12)
            np.testing.assert_allclose([np.asarray(v)[j] for v in pv], ps, rtol=0,
                                       atol=2e-11 * max(1.0, max(map(abs, ps))))
            if n > 1:
                assert np.asarray(dv)[j] == pytest.approx(ds, rel=0,
                                                          abs=2e-11 * max(1.0, abs(ds)))


def test_order_ten_compiles_and_runs(seed):
    """n = 10 compiles and evaluates to finite values (speed is a benchmark, not a test)."""
    chain_function.cache_clear()
    t0 = time.perf_counter()
    cf = chain_function(10, 1)
    elapsed = time.perf_counter() - t0
    rng = np.random.default_rng(seed)
    x = tuple(rng.uniform(-1, 1, 10))
    z, phi, dphi = cf.scalar(0.5, x, 11.0, 1.0, 0.5)
    assert len(z) == 10 and len(phi) == 10
    assert all(math.isfinite(v) for v in (*z, *phi, dphi))
    assert z[0] == x[0] and z[1] == pytest.approx(x[1] + phi[0], rel=1e-15)
    assert cf.n_ops > chain_function(5, 1).n_ops > chain_function(2, 1).n_ops
    print(f"chain_function(10, 1): {cf.n_ops} ops, compiled in {elapsed:.3f} s")


def test_r0_ignores_mu_and_relations(seed):
    rng = np.random.default_rng(seed)
    x = tuple(rng.uniform(-1, 1, 4))
    cf = chain_function(4, 0)
    assert cf.scalar(0.0, x, 2.0, 1.0, 0.5) == cf.scalar(123.0, x, 2.0, 1.0, 0.5)
    # z_{i+1} = x_{i+1} + phi_i for every compiled order (eq. 8)
    for n in (2, 4, 6):
        xs = tuple(rng.uniform(-1, 1, n))
        z, phi, _ = chain_function(n, 1).scalar(0.7, xs, n + 1.0, 1.0, 1.0)
        for i in range(n - 1):
            assert z[i + 1] == pytest.approx(xs[i + 1] + phi[i], rel=1e-15, abs=1e-15)


def test_ntv_auxiliary_wrapper(seed):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, 3)
    assert ntv_auxiliary(x, 0.4, 6.0, 1.0, 1.0) == chain_function(3, 1).scalar(
        0.4, tuple(x), 6.0, 1.0, 1.0)


def test_invalid_orders():
    with pytest.raises(ValueError, match="order"):
        chain_source(0, 1)
    with pytest.raises(ValueError, match=r"ntv\.r"):
        chain_source(3, 2)

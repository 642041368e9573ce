"""Tests of pt_core.observer and pt_core.observer_gains (Section 4.1, eqs. 29-31, Lemma 2,
Example 2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from pt_core.observer import AFTER_T_CHOICES, PrescribedTimeObserver, observer_canonical_form
from pt_core.observer_gains import frozen_rate_factor, gain_polynomials, observer_gains


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------

def shift(n):
    return np.diag(np.ones(n - 1), 1)


def plant_A(a):
    n = len(a)
    A = shift(n)
    A[-1, :] += a
    return A


def example2_gains(t, T, m0, r):
    """Example 2's printed closed form (n = 2)."""
    mu1 = T / (T - t)
    g1 = r[0] + 2.0 * (m0 + 2) / T * mu1
    g2 = r[1] + r[0] * (m0 + 2) / T * mu1 + (m0 + 1) * (m0 + 2) / T**2 * mu1**2
    return np.array([g1, g2])


def paper_recursion_gains(t, n, T, m0, r, corrected):
    """The paper's printed recursion for g_i (eq. after 30).

    pbar_{i,i} = 1, pbar_{i,j} = 0 for j > i (printed j >= i), pbar_{n+1,j} = 0, and
    pbar_{i,j-1} = -(n+m0+i-j)/T pbar_{i,j} + pbar_{i+1,j}.  The sum factor is
    mu1^(i-j) if ``corrected``, the printed mu1^(n-j) otherwise (docs/observer.md,
    section 4).
    """
    mu = T / (T - t)
    pb = {(n + 1, j): 0 for j in range(1, n + 1)}
    for i in range(n, 0, -1):
        pb[(i, i)] = 1
        for j in range(i, 1, -1):
            pb[(i, j - 1)] = -(n + m0 + i - j) / T * pb[(i, j)] + pb[(i + 1, j)]
    g = []
    for i in range(1, n + 1):
        nxt = pb[(i + 1, 1)] if i < n else 0  # g_n line: (2n+m0-1)/T pbar_{n,1}
        gi = ((n + m0 + i - 1) / T * pb[(i, 1)] - nxt) * mu**i + r[i - 1]
        for j in range(1, i):
            gi -= g[j - 1] * pb[(i, j)] * mu ** ((i - j) if corrected else (n - j))
        g.append(gi)
    return np.array(g)


def hurwitz_r(roots):
    return np.real(np.poly(roots))[1:]


def error_rhs_factory(n, T, m0, r):
    P = gain_polynomials(n, m0, r)
    powers = np.arange(n + 1)

    def g_of(t):
        return P @ (1.0 / (T - t)) ** powers

    def f(t, e):
        de = np.zeros(n)
        de[:-1] = e[1:]
        return de - g_of(t) * e[0]

    def jac(t, e):
        Jm = shift(n)
        Jm[:, 0] -= g_of(t)
        return Jm

    return f, jac


# ---------------------------------------------------------------------------
# observer canonical form (eq. 29)
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_canonical_form_random(n):
    rng = np.random.default_rng(100 + n)
    for _ in range(5):
        a = rng.normal(size=n)
        c = rng.normal(size=n)
        M, Bxi, Dxi = observer_canonical_form(a, c)
        Minv = np.linalg.inv(M)
        A = plant_A(a)
        B = np.zeros(n)
        B[-1] = 1.0
        e1 = np.zeros(n)
        e1[0] = 1.0
        A_xi = shift(n) + np.outer(Dxi, e1)
        tol = 2e-15 * np.linalg.cond(M)     # measured at most 2.4e-16 cond(M)
        np.testing.assert_allclose(M @ A @ Minv, A_xi, rtol=0, atol=tol)
        np.testing.assert_allclose(M @ B, Bxi, rtol=0, atol=tol)
        np.testing.assert_allclose(c @ Minv, e1, rtol=0, atol=tol)
        np.testing.assert_array_equal(Bxi, c[::-1])
        np.testing.assert_array_equal(Dxi, a[::-1])


def test_canonical_form_example2_is_identity():
    M, Bxi, Dxi = observer_canonical_form([0.0, 0.0], [1.0, 0.0])
    np.testing.assert_array_equal(M, np.eye(2))
    np.testing.assert_array_equal(Bxi, [0.0, 1.0])
    np.testing.assert_array_equal(Dxi, [0.0, 0.0])


# ---------------------------------------------------------------------------
# gains
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("m0", [1, 2, 3, 7])
@pytest.mark.parametrize("T", [0.5, 4.0, 10.0])
@pytest.mark.parametrize("r", [(1.0, 1.0), (2.0, 1.0), (3.0, 0.5), (10.0, 25.0)])
def test_n2_matches_example2(m0, T, r):
    ts = np.concatenate([np.linspace(0.0, 0.999 * T, 50), T - np.logspace(-1, -9, 9) * T])
    obs = PrescribedTimeObserver([0.0, 0.0], [1.0, 0.0], T, m0, r, [0.0, 0.0])
    for t in ts:
        ref = example2_gains(t, T, m0, r)
        # measured at most 4.4e-16 (round-off; Python floats, no libm)
        np.testing.assert_allclose(observer_gains(t, 2, T, m0, r), ref, rtol=4e-15)
        np.testing.assert_allclose(obs.gains(t), ref, rtol=4e-15)


def test_gain_polynomials_n2_exact():
    P = gain_polynomials(2, 3, [1.5, 0.25])
    p = 5
    np.testing.assert_array_equal(P, [[1.5, 2 * p, 0.0], [0.25, 1.5 * p, p * (p - 1)]])


def test_gain_polynomials_n1():
    # n = 1: g1 = r1 + (m0 + 1) delta, e1 = (T - t)^(m0+1)/T^(m0+1) exp(-r1 t) e1(0)
    np.testing.assert_array_equal(gain_polynomials(1, 4, [2.0]), [[2.0, 5.0]])


def _conjugation_difference(n, p_value, r, g, t, T):
    """mu1^-p P(D) mu1^p e - (e^(n) + sum_q D^(n-q)(g_q e)), sympy-differentiated."""
    e = sp.Function("e")(t)
    ps = sp.Symbol("p", positive=True)
    mu1 = T / (T - t)
    rr = [sp.Integer(1)] + list(r)
    w = mu1**ps * e
    lhs = sum(rr[k] * sp.diff(w, t, n - k) for k in range(n + 1)) / mu1**ps
    lhs = sp.powsimp(sp.expand(lhs)).subs(ps, p_value)
    rhs = sp.diff(e, t, n) + sum(sp.diff(g[q - 1] * e, t, n - q) for q in range(1, n + 1))
    return sp.cancel(sp.expand(lhs - rhs))


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_sympy_conjugation_generic(n):
    """Closed form with symbolic r and m0 satisfies the operator identity."""
    t, T = sp.symbols("t T", positive=True)
    m0 = sp.Symbol("m0", positive=True, integer=True)
    rs = sp.symbols(f"r1:{n + 1}")
    rr = (1,) + rs
    p = m0 + n
    d = 1 / (T - t)
    g = [sum(rr[q - j] * sp.binomial(n - q + j, j) * sp.ff(p, j) * d**j for j in range(q + 1))
         for q in range(1, n + 1)]
    assert _conjugation_difference(n, p, rs, g, t, T) == 0


@pytest.mark.parametrize("n", [2, 3, 4, 5])
@pytest.mark.parametrize("m0", [1, 2, 4])
def test_sympy_conjugation_code(n, m0):
    """gain_polynomials (the code) satisfies the operator identity exactly.

    Integer r (roots -1..-n) makes every coefficient an exact integer, so the
    float array converts to sympy without rounding.
    """
    t, T = sp.symbols("t T", positive=True)
    r = [int(v) for v in np.round(hurwitz_r(-np.arange(1, n + 1)))]
    P = gain_polynomials(n, m0, r)
    assert np.all(P == np.round(P))
    d = 1 / (T - t)
    g = [sum(sp.Integer(int(P[q, j])) * d**j for j in range(n + 1)) for q in range(n)]
    assert _conjugation_difference(n, m0 + n, [sp.Integer(v) for v in r], g, t, T) == 0
    # sanity: the check is sensitive (perturb one coefficient)
    g_bad = list(g)
    g_bad[-1] = g_bad[-1] + d
    assert _conjugation_difference(n, m0 + n, [sp.Integer(v) for v in r], g_bad, t, T) != 0


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_corrected_paper_recursion_equals_closed_form(n):
    """The printed recursion read with j > i and mu1^(i-j) (docs/observer.md, section 4)
    is our closed form.
    """
    rng = np.random.default_rng(7 + n)
    for m0 in (1, 2, 5):
        r = hurwitz_r(-rng.uniform(0.5, 3.0, size=n))
        T = 2.5
        for t in np.linspace(0.0, 0.99 * T, 20):
            np.testing.assert_allclose(paper_recursion_gains(t, n, T, m0, r, True),
                                       observer_gains(t, n, T, m0, r),
                                       rtol=1e-12)    # measured 1.2e-13 (the recursion cancels)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_corrected_paper_recursion_symbolic(n):
    """Same, with symbolic t, T, m0, r (exact equality; n = 5 also holds but
    takes ~20 s in sympy, so it is covered numerically above).
    """
    t, T = sp.symbols("t T", positive=True)
    m0 = sp.Symbol("m0", positive=True, integer=True)
    rs = sp.symbols(f"r1:{n + 1}")
    rr = (1,) + rs
    d = 1 / (T - t)
    closed = [sum(rr[q - j] * sp.binomial(n - q + j, j) * sp.ff(m0 + n, j) * d**j
                  for j in range(q + 1)) for q in range(1, n + 1)]
    rec = paper_recursion_gains(t, n, T, m0, rs, True)
    lit = paper_recursion_gains(t, n, T, m0, rs, False)
    for q in range(n):
        assert sp.cancel(sp.expand(rec[q] - closed[q])) == 0
        if q >= 1 and n >= 3:
            assert sp.cancel(sp.expand(lit[q] - closed[q])) != 0


def test_literal_paper_recursion_differs_for_n_ge_3():
    """As printed, with mu1^(n-j), the recursion agrees for n = 2 only, and for n = 4, 5
    its frozen error matrix J - g e1^T is unstable at t = 0.9 T; integrated,
    the n = 4 error grows beyond 1e6 before 0.99 T.  Hence not implemented.
    """
    T, m0 = 1.0, 1
    for n in (2, 3, 4, 5):
        r = hurwitz_r(-np.ones(n))
        lit = paper_recursion_gains(0.5, n, T, m0, r, False)
        ours = observer_gains(0.5, n, T, m0, r)
        if n == 2:
            np.testing.assert_allclose(lit, ours, rtol=1e-15)     # measured: identical
        else:
            # not close at all: measured largest relative difference 9.6 (n = 3) to 1.7e4 (n = 5)
            assert np.max(np.abs(lit - ours) / np.abs(ours)) > 1.0
        if n >= 4:
            g_lit = paper_recursion_gains(0.9, n, T, m0, r, False)
            g_ours = observer_gains(0.9, n, T, m0, r)
            assert np.max(np.roots(np.r_[1.0, g_lit]).real) > 0.0
            assert np.max(np.roots(np.r_[1.0, g_ours]).real) < 0.0

    n = 4
    r = hurwitz_r(-np.ones(n))

    def f(t, e):
        g = paper_recursion_gains(t, n, T, m0, r, False)
        return np.r_[e[1:], 0.0] - g * e[0]

    def big(t, e):
        return np.max(np.abs(e)) - 1e6
    big.terminal = True
    sol = solve_ivp(f, (0.0, 0.99 * T), np.ones(n), method="Radau", rtol=1e-8, atol=1e-12,
                    events=big)
    assert sol.status == 1 and sol.t[-1] < 0.99 * T


def test_frozen_rates_are_laguerre_zeros():
    """For large delta the frozen error matrix J - g e1^T has eigenvalues
    -delta x_k + O(1), x_k the zeros of the generalized Laguerre L_n^(m0).
    """
    from scipy.special import roots_genlaguerre
    for n in range(1, 7):
        for m0 in (1, 3, 6):
            x, _ = roots_genlaguerre(n, m0)
            # measured 1.2e-14 (np.roots against scipy's Laguerre zeros)
            assert frozen_rate_factor(n, m0) == pytest.approx(x.max(), rel=1e-13)
            r = hurwitz_r(-np.ones(n))
            d = 1e6
            g = gain_polynomials(n, m0, r) @ d ** np.arange(n + 1)
            ev = np.sort(np.roots(np.r_[1.0, g]).real) / d
            np.testing.assert_allclose(ev, np.sort(-x), atol=1e-5)   # measured 1.0e-6 = O(1/d)
    # measured: identical; np.roots (LAPACK) may differ by a few ulp elsewhere
    assert frozen_rate_factor(2, 3) == pytest.approx(5 + math.sqrt(5), rel=1e-14)


def test_frozen_eigenvalues_hurwitz_before_T():
    """The gains frozen at any t < T give a Hurwitz error matrix (checked on
    a grid for n = 1..6; proven only for large delta, see the Laguerre test).
    """
    rng = np.random.default_rng(11)
    for n in range(1, 7):
        for m0 in (1, 2, 5):
            r = hurwitz_r(-rng.uniform(0.3, 4.0, size=n))
            obs = PrescribedTimeObserver(np.zeros(n), np.eye(n)[0], 1.0, m0, r, np.zeros(n))
            for t in np.concatenate([np.linspace(0.0, 0.99, 60), 1.0 - np.logspace(-3, -9, 7)]):
                assert np.max(obs.frozen_error_eigenvalues(t).real) < 0.0, (n, m0, t)


# ---------------------------------------------------------------------------
# error dynamics (eq. 31, Lemma 2)
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_error_reaches_zero_at_T(n):
    rng = np.random.default_rng(40 + n)
    T, m0 = 2.0, 2
    p = m0 + n
    lam = -(1.0 + 0.5 * np.arange(n))  # distinct roots of s^n + r1 s^(n-1) + ... + rn
    r = hurwitz_r(lam)
    f, jac = error_rhs_factory(n, T, m0, r)
    e0 = rng.normal(size=n)
    tf = 0.999 * T
    sol = solve_ivp(f, (0.0, tf), e0, method="Radau", rtol=1e-10, atol=1e-14, jac=jac,
                    dense_output=True)
    assert sol.success
    assert np.linalg.norm(sol.y[:, -1]) < 3e-7 * np.linalg.norm(e0)   # measured 4.0e-8 (n = 5)
    ts = np.linspace(0.0, tf, 400)
    E = sol.sol(ts)
    mu1 = T / (T - ts)
    # Lemma 2 (docs/observer.md, section 3): e_i ~ mu1^-(p-i+1); the scaled components stay
    # bounded
    for i in range(n):
        scaled = np.abs(E[i]) * mu1 ** (p - i)
        assert np.all(np.isfinite(scaled))
        assert scaled.max() < 500 * np.linalg.norm(e0)    # measured 1.8 (n = 2) to 79 (n = 5)
    # w = mu1^p e1 stays bounded by |e(0)| times a modest constant up to 0.999 T
    w = mu1**p * E[0]
    assert np.abs(w).max() < 10 * np.linalg.norm(e0)      # measured 1.34 (n = 4)

    # w obeys the Hurwitz ODE: it is a combination of exp(lambda_k t).
    # Tight tolerances; stop at 0.95 T so mu1^p does not amplify atol.
    sol2 = solve_ivp(f, (0.0, 0.95 * T), e0, method="Radau", rtol=1e-12, atol=1e-30,
                     jac=jac, dense_output=True)
    ts2 = np.linspace(0.0, 0.95 * T, 200)
    w2 = (T / (T - ts2)) ** p * sol2.sol(ts2)[0]
    basis = np.exp(np.outer(ts2, lam))
    coef, *_ = np.linalg.lstsq(basis, w2, rcond=None)
    # measured at most 7.9e-13 relative (n = 5)
    assert np.max(np.abs(basis @ coef - w2)) < 5e-12 * np.max(np.abs(w2))
    assert abs(w2[0] - e0[0]) <= 1e-15 * abs(e0[0])       # measured: exact (mu1(0) = 1)


# ---------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------

GOOD = dict(a=[0.0, 0.0], c=[1.0, 0.0], T=4.0, m0=3, r=[1.0, 1.0], xhat0=[0.0, 0.0])


def make(**kw):
    args = dict(GOOD)
    args.update(kw)
    return PrescribedTimeObserver(**args)


@pytest.mark.parametrize("kw, name", [
    (dict(r=[-1.0, 1.0]), "r"),
    (dict(r=[1.0, -1.0]), "r"),
    (dict(r=[0.0, 1.0]), "r"),
    (dict(r=[1.0, 1.0, 1.0]), "r"),
    (dict(r=[1.0]), "r"),
    (dict(r=[1.0, float("nan")]), "r"),
    (dict(a=[0.0, 0.0, 0.0], c=[1, 0, 0], r=[1.0, 1.0, 2.0], xhat0=[0, 0, 0]), "r"),
    (dict(m0=0), "m0"),
    (dict(m0=-2), "m0"),
    (dict(m0=2.5), "m0"),
    (dict(T=0.0), "T"),
    (dict(T=-1.0), "T"),
    (dict(T=float("inf")), "T"),
    (dict(c=[0.0, 1.0]), "system.c"),
    (dict(c=[0.0, 0.0]), "system.c"),
    (dict(c=[1.0, 0.0, 0.0]), "system.c"),
    (dict(a=[]), "system.a"),
    (dict(a=[0.0, float("inf")]), "system.a"),
    (dict(xhat0=[0.0]), "xhat0"),
    (dict(after_T="hold"), "after_T"),
    (dict(output_hold="cubic"), "output_hold"),
    (dict(freeze_before=-0.1), "guard.freeze_before"),
    (dict(freeze_before=4.0), "guard.freeze_before"),
    (dict(switch_before=-1e-3), "guard.switch_before"),
    (dict(switch_before=5.0), "guard.switch_before"),
    (dict(substeps=0), "substeps"),
    (dict(substeps=1.5), "substeps"),
])
def test_bad_input(kw, name):
    with pytest.raises(ValueError, match="^" + name.replace(".", r"\.") + ":"):
        make(**kw)


def test_bad_input_functions():
    with pytest.raises(ValueError, match=r"^r:"):
        gain_polynomials(2, 1, [-1.0, 1.0])
    with pytest.raises(ValueError, match=r"^m0:"):
        gain_polynomials(2, 0, [1.0, 1.0])
    with pytest.raises(ValueError, match=r"^T:"):
        observer_gains(0.0, 2, 0.0, 1, [1.0, 1.0])
    with pytest.raises(ValueError, match=r"t"):
        observer_gains(4.0, 2, 4.0, 1, [1.0, 1.0])
    with pytest.raises(ValueError, match=r"^system\.c:"):
        observer_canonical_form([0.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    obs = make()
    with pytest.raises(ValueError, match=r"t"):
        obs.gains(float("nan"))
    with pytest.raises(ValueError, match=r"dt"):
        obs.step(0.0, -1e-3, 0.0, 0.0, 0.0)


def test_paper_printed_sign_example_is_accepted():
    # r1 = r2 = 1 with the sign under which Example 2 converges: s^2 + s + 1 is Hurwitz
    # (docs/observer.md, section 4)
    obs = make(r=[1.0, 1.0])
    np.testing.assert_array_equal(obs.r, [1.0, 1.0])


# ---------------------------------------------------------------------------
# guard
# ---------------------------------------------------------------------------

GUARDS = [(0.0, 0.0), (0.01, 0.0), (0.0, 0.01), (0.01, 0.005), (0.005, 0.01), (2.0, 0.0)]


@pytest.mark.parametrize("fb, sb", GUARDS)
@pytest.mark.parametrize("after_T", AFTER_T_CHOICES)
def test_guard_gains_finite(fb, sb, after_T):
    T = 4.0
    obs = make(freeze_before=fb, switch_before=sb, after_T=after_T)
    for t in [0.0, -1.0, -1e300, float("-inf"), T - 1e-15, np.nextafter(T, 0.0), T,
              T + 1.0, 1e300, float("inf"), T - fb, T - sb]:
        g = obs.gains(t)
        assert g.shape == (2,) and np.all(np.isfinite(g)), (t, g)
        assert obs.phase(t) in ("prescribed_time", "after_T")
    after = np.asarray(GOOD["r"]) if after_T == "constant_gains" else np.zeros(2)
    for t in [T, T + 1.0, 1e300, float("inf")]:
        np.testing.assert_array_equal(obs.gains(t), after)
        assert obs.phase(t) == "after_T"
    np.testing.assert_array_equal(obs.gains(-1.0), obs.gains(0.0))


def test_guard_extreme_parameters_finite():
    # tiny T, large m0 and n: the overflow bound on delta keeps gains finite
    for T in (1e-300, 1e-6, 1.0, 1e9):   # 1e9: the largest T the parameter's rule allows
        for m0 in (1, 100):
            n = 6
            r = hurwitz_r(-np.arange(1, n + 1))
            obs = PrescribedTimeObserver(np.zeros(n), np.eye(n)[0], T, m0, r, np.zeros(n))
            for t in (0.0, T * (1 - 1e-12), np.nextafter(T, 0.0), T, 2 * T):
                g = obs.gains(t)
                assert np.all(np.isfinite(g)) and np.max(np.abs(g)) <= 1e300   # GAIN_MAX, a cap


def test_phase_switch_and_freeze():
    T, fb, sb = 4.0, 0.02, 0.01
    obs = make(freeze_before=fb, switch_before=sb)
    ts = T - sb
    assert obs.t_switch == ts
    assert obs.phase(np.nextafter(ts, 0.0)) == "prescribed_time"
    assert obs.phase(ts) == "after_T"
    assert obs.phase(0.0) == "prescribed_time"
    np.testing.assert_array_equal(obs.gains(ts), [1.0, 1.0])
    frozen = observer_gains(T - fb, 2, T, 3, [1.0, 1.0])
    for t in np.linspace(T - fb, np.nextafter(ts, 0.0), 7):
        np.testing.assert_array_equal(obs.gains(t), frozen)
    for t in np.linspace(0.0, T - fb, 7):
        np.testing.assert_allclose(obs.gains(t), observer_gains(t, 2, T, 3, [1.0, 1.0]),
                                   rtol=1e-15)      # measured: identical
    # no guard: phase switches at T; delta capped at MU1_MAX / T
    obs0 = make()
    assert obs0.phase(np.nextafter(T, 0.0)) == "prescribed_time"
    assert obs0.phase(T) == "after_T"
    d = obs0.delta_max
    assert d == 1e12 / T                  # MU1_MAX / T, exactly
    np.testing.assert_array_equal(obs0.gains(np.nextafter(T, 0.0)),
                                  obs0.gain_poly @ np.array([1.0, d, d * d]))


# ---------------------------------------------------------------------------
# rhs, step
# ---------------------------------------------------------------------------

def test_rhs_matches_x_coordinates():
    rng = np.random.default_rng(3)
    n = 3
    a, c = rng.normal(size=n), rng.normal(size=n)
    r = hurwitz_r([-1.0, -2.0, -3.0])
    obs = PrescribedTimeObserver(a, c, 2.0, 2, r, np.zeros(n))
    A = plant_A(a)
    B = np.eye(n)[-1]
    for t in (0.0, 1.0, 1.9, 2.5):
        xhat = rng.normal(size=n)
        u, y = rng.normal(), rng.normal()
        lhs = obs.Minv @ obs.rhs(t, obs.M @ xhat, u, y)
        # x-coordinates: xhat' = A xhat + B u + Minv (Dxi + g) (y - c xhat)
        ref = A @ xhat + B * u + obs.Minv @ (obs.Dxi + obs.gains(t)) * (y - c @ xhat)
        # measured 8.7e-16 relative; the floor of round-off through LAPACK's M^-1
        np.testing.assert_allclose(lhs, ref, rtol=1e-14, atol=0)


def test_reset_and_properties():
    obs = make(xhat0=[1.0, 2.0])
    np.testing.assert_array_equal(obs.xhat, [1.0, 2.0])
    np.testing.assert_array_equal(obs.xihat, obs.M @ np.array([1.0, 2.0]))
    obs.step(0.0, 0.01, 0.3, 4.0, 3.9)
    assert not np.array_equal(obs.xhat, [1.0, 2.0])
    obs.reset()
    np.testing.assert_array_equal(obs.xhat, [1.0, 2.0])
    obs.reset([5.0, -1.0])
    np.testing.assert_array_equal(obs.xhat, [5.0, -1.0])
    before = obs.xhat
    obs.step(1.0, 0.0, 1.0, 2.0, 3.0)
    np.testing.assert_array_equal(obs.xhat, before)
    with pytest.raises(ValueError, match=r"^xhat0:"):
        obs.reset([1.0, 2.0, 3.0])


def run_example2(dt=1e-3, t_end=6.0, **kw):
    """Example 2's observer (a = 0, c = e1, r = [1, 1], m0 = 3, T = 4, xhat0 = 0)
    on the exact plant x1 = 4 - 3t, x2 = -3 (u = 0), sampled at 1/dt.
    """
    obs = make(**kw)
    N = int(round(t_end / dt))
    errs = np.empty(N + 1)
    errs[0] = np.linalg.norm(obs.xhat - [4.0, -3.0])
    traj = []
    for k in range(N):
        t0, t1 = k * dt, (k + 1) * dt
        xh = obs.step(t0, dt, 0.0, 4.0 - 3.0 * t0, 4.0 - 3.0 * t1)
        traj.append(xh)
        errs[k + 1] = np.linalg.norm(xh - [4.0 - 3.0 * t1, -3.0])
    return errs, np.array(traj)


def test_step_example2_sampled_1khz():
    errs, _ = run_example2(freeze_before=0.01)
    k_T = 4000
    assert errs[0] == 5.0
    assert errs[k_T] < 1e-12          # measured 1.8e-13 (y is linear: only round-off)
    assert errs[k_T - 100] < 5e-7     # measured 6.9e-8; t = 3.9: mu1^-(m0+1) = 40^-4 = 3.9e-7
    assert np.max(errs[k_T:]) < 2e-12  # after T (constant gains): measured 3.0e-13
    assert np.all(np.isfinite(errs))


def test_step_example2_open_loop_after_T_bounded():
    errs, _ = run_example2(freeze_before=0.01, after_T="open_loop")
    assert errs[4000] < 1e-12           # measured 1.8e-13
    assert np.max(errs[4000:]) < 2e-12  # measured 2.9e-13


def test_step_deterministic():
    e1, tr1 = run_example2(dt=1e-3, t_end=4.5, freeze_before=0.01, substeps=2)
    e2, tr2 = run_example2(dt=1e-3, t_end=4.5, freeze_before=0.01, substeps=2)
    assert np.array_equal(tr1, tr2) and np.array_equal(e1, e2)


def run_damped(fb, sb, hold, substeps=1, dt=1e-3, t_end=5.0):
    """Non-polynomial output: a = [-2, -1], c = [1, 0.5], u = 0, exact plant."""
    a = np.array([-2.0, -1.0])
    c = np.array([1.0, 0.5])
    obs = PrescribedTimeObserver(a, c, 4.0, 3, [1.0, 1.0], [0.0, 0.0],
                                 freeze_before=fb, switch_before=sb, output_hold=hold,
                                 substeps=substeps)
    E = expm(plant_A(a) * dt)
    x = np.array([4.0, -3.0])
    errs = []
    for k in range(int(round(t_end / dt))):
        xn = E @ x
        xh = obs.step(k * dt, dt, 0.0, float(c @ x), float(c @ xn))
        x = xn
        errs.append(np.linalg.norm(xh - x))
    return np.array(errs)


def test_step_guard_needed_for_sampled_data():
    """Without a guard the last samples before T amplify the interpolation
    error of y (measured: 2.6e18 at T); freeze_before = 10 samples fixes it
    (measured 2.7e-6 linear hold, 5.1e-3 zero hold), and so does switch_before
    = 10 samples (2.2e-6).
    """
    k_T = 3999  # estimate at t = 4.0
    guarded = run_damped(0.01, 0.0, "linear")
    assert guarded[k_T] < 1e-5            # measured 2.7e-6
    assert guarded[k_T:].max() < 1e-5     # measured 2.7e-6
    switched = run_damped(0.0, 0.01, "linear")
    assert switched[k_T] < 1e-5           # measured 2.2e-6
    zoh = run_damped(0.01, 0.0, "zero")
    assert zoh[k_T] < 1e-2                # measured 5.1e-3
    naive = run_damped(0.0, 0.0, "linear")
    assert np.all(np.isfinite(naive))
    assert naive[k_T] > 3e17              # measured 2.6e18

"""The laws Example 1 compares against: u = -Kx (Theorem 1, r = 0, a, b -> 0) and
Song et al. (2017).

* K = ntv_linear_limit_gains(n, k): the closed form [k^3 + 2k, 3k^2 + 2, 3k] for n = 3
  from a sympy derivation of the linear recursion, the same recursion numerically for
  n = 2..6, the similarity A - BK ~ (J - J^T) - kI (so eig = -k + i eig(J - J^T)), and the
  NTV law with tiny a = b converging to -Kx at the rate O(a^2) of tanh(a z)/a.
* Song2017 ("corrected" reading v^-m, see pt_core.baselines): along the closed loop
  ds/dt = -k mu0 s with s = w1^(n-1) + sum k_i w1^(i-1), mu0 = (tp/(tp-t))^m, its
  derivatives taken symbolically (independent of the rising-factorial formula).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from pt_core.baselines import LinearStateFeedback, Song2017, ntv_linear_limit_gains
from pt_core.ntv import NTVStateFeedback
from pt_core.schedule import PHASE_ASYMPTOTIC, PHASE_POST, PHASE_PRESCRIBED



def _sympy_linear_gains(n):
    """K(k) of phi_n for h = identity, r = 0, derived with sympy (the recursion (7)-(8))."""
    xs = sp.symbols(f"x1:{n + 1}")
    k = sp.Symbol("k", positive=True)

    def D(f):
        return sum(sp.diff(f, xs[j]) * xs[j + 1] for j in range(n - 1))
    z = [xs[0]]
    phi = [k * xs[0]]
    for i in range(2, n + 1):
        zi = xs[i - 1] + phi[-1]
        phi.append(sp.expand(z[-1] + D(phi[-1]) + k * zi))
        z.append(zi)
    return k, [sp.expand(phi[-1]).coeff(xs[j]) for j in range(n)]


def test_example1_closed_form_symbolic():
    k, K = _sympy_linear_gains(3)
    closed = [k ** 3 + 2 * k, 3 * k ** 2 + 2, 3 * k]
    assert all(sp.simplify(a - b) == 0 for a, b in zip(K, closed))


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_linear_gains_match_symbolic_recursion(n, seed):
    ksym, K = _sympy_linear_gains(n)
    rng = np.random.default_rng(seed + n)
    for kval in (0.5, float(rng.uniform(0.1, 5.0))):
        expect = [float(c.subs(ksym, kval)) for c in K]
        np.testing.assert_allclose(ntv_linear_limit_gains(n, kval), expect,
                                   rtol=2.5e-15)      # measured 2.8e-16 (round-off)
    if n == 3:
        kv = 0.5
        np.testing.assert_allclose(ntv_linear_limit_gains(3, kv),
                                   [kv ** 3 + 2 * kv, 3 * kv ** 2 + 2, 3 * kv],
                                   rtol=1e-15)        # measured: identical


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
def test_linear_closed_loop_spectrum(n, seed):
    """z = T x turns x' = (J - B K) x into z' = (J - J^T - kI) z (eq. 10 with h = id)."""
    k = float(np.random.default_rng(seed + n).uniform(0.2, 3.0))
    K = ntv_linear_limit_gains(n, k)
    J = np.eye(n, k=1)
    A = J.copy()
    A[-1, :] -= K
    ev = np.linalg.eigvals(A)
    skew = np.linalg.eigvals(J - J.T)                  # purely imaginary
    # the eigenvalue -k has multiplicity n in real part: compare real and imaginary parts
    # measured 4.2e-14 max(1, k) and 6.1e-14 (LAPACK eigenvalues; other seeds up to 1.4e-13)
    np.testing.assert_allclose(ev.real, -k, rtol=0, atol=5e-13 * max(1.0, k))
    np.testing.assert_allclose(np.sort(ev.imag), np.sort(skew.imag), rtol=0, atol=5e-13)


def test_ntv_r0_tends_to_linear_law(seed):
    """NTV r = 0 with a = b -> 0 equals -Kx up to O(a^2) (h = tanh(a z)/a = z - a^2 z^3/3...)."""
    rng = np.random.default_rng(seed)
    k = 0.5
    K = ntv_linear_limit_gains(3, k)
    lin = LinearStateFeedback(K)
    X = rng.uniform(-1, 1, (5, 3))
    errs = []
    for a in (1e-2, 1e-3, 1e-4):
        law = NTVStateFeedback(3, [0, 0, 0], k, a, a, r=0)
        errs.append(max(abs(law.compute(0.0, tuple(x)).u - lin.compute(0.0, tuple(x)).u)
                        for x in X))
    assert errs[-1] < 8e-8      # measured 9.6e-9 (1.9e-9 to 3.2e-8 for other seeds)
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 99.8) & (ratios < 100.2)), ratios   # measured 99.991, 99.9999
    # the law with b = a/2 is O(a) away instead (h = z + (b - a) z^2 / 2 + ...)
    e1 = max(abs(NTVStateFeedback(3, [0, 0, 0], k, 1e-3, 5e-4, r=0).compute(0.0, tuple(x)).u
                 - lin.compute(0.0, tuple(x)).u) for x in X)
    e2 = max(abs(NTVStateFeedback(3, [0, 0, 0], k, 1e-4, 5e-5, r=0).compute(0.0, tuple(x)).u
                 - lin.compute(0.0, tuple(x)).u) for x in X)
    assert 9.95 < e1 / e2 < 10.05       # measured 10.005


def test_linear_state_feedback(seed):
    rng = np.random.default_rng(seed)
    K = [1.0, 2.0, 3.0]
    law = LinearStateFeedback(K, u_max=2.0)
    x = (0.1, -0.2, 0.3)
    out = law.compute(5.0, x)
    # measured 1.9e-16
    assert out.u == pytest.approx(-(0.1 - 0.4 + 0.9), rel=1e-15) and out.phase == PHASE_ASYMPTOTIC
    X = rng.normal(size=(3, 6))
    np.testing.assert_allclose(law.compute_batch(0.0, X), np.clip(-(np.array(K) @ X), -2, 2),
                               rtol=1e-15)            # measured: identical
    assert abs(law.compute(0.0, (10.0, 0.0, 0.0)).u) == 2.0
    with pytest.raises(ValueError, match="linear.gains"):
        LinearStateFeedback([])
    with pytest.raises(ValueError, match="linear.k"):
        ntv_linear_limit_gains(3, 0.0)


# --------------------------------------------------------------------------- Song et al.

def _song_s(n, tp, gains, t, x):
    """s = w1^(n-1) + sum_i k_i w1^(i-1), w1 = mu0 x1, derivatives of mu0 by sympy."""
    m = n + 1
    ts = sp.Symbol("t")
    mu0 = (sp.Integer(1) * tp / (tp - ts)) ** m
    d = [float(sp.diff(mu0, ts, j).subs(ts, t)) for j in range(n)]
    w = [sum(math.comb(i, j) * d[j] * x[i - j] for j in range(i + 1)) for i in range(n)]
    return w[n - 1] + sum(gains[i - 1] * w[i - 1] for i in range(1, n)), d[0]


@pytest.mark.parametrize("n", [2, 3, 4])
def test_song_closed_loop_sliding_variable(n, seed):
    """Corrected reading: ds/dt = -k mu0 s exactly (central differences of s along the
    closed-loop vector field); the printed reading v^+m violates it.
    """
    rng = np.random.default_rng(seed + n)
    tp, k = 6.2, 1.0
    gains = [0.6] * (n - 1)
    law = Song2017(n, tp, k, gains)
    printed = Song2017(n, tp, k, gains, reading="printed")
    for t in (0.5, 3.0, 5.0):
        x = rng.uniform(-1, 1, n)
        u = law.compute(t, tuple(x)).u
        f = np.append(x[1:], u)
        eps = 1e-6
        sp_, _ = _song_s(n, tp, gains, t + eps, x + eps * f)
        sm_, _ = _song_s(n, tp, gains, t - eps, x - eps * f)
        s0, mu0 = _song_s(n, tp, gains, t, x)
        ds = (sp_ - sm_) / (2 * eps)
        # measured 2.1e-10 relative (3.5e-10 for other seeds): the differences' round-off
        assert ds == pytest.approx(-k * mu0 * s0, rel=2e-9, abs=2e-9 * mu0 * max(1.0, abs(s0)))
        up = printed.compute(t, tuple(x)).u
        fp = np.append(x[1:], up)
        dsp = (_song_s(n, tp, gains, t + eps, x + eps * fp)[0]
               - _song_s(n, tp, gains, t - eps, x - eps * fp)[0]) / (2 * eps)
        # measured at least 0.22 (0.15 for other seeds)
        assert abs(dsp + k * mu0 * s0) > 0.03 * abs(k * mu0 * s0)


def test_song_readings_and_stiffness():
    """The printed reading (v^+4) is far stiffer near tp than the corrected one (v^-4)."""
    tp = 6.2
    x = (0.01, -0.01, 0.01)
    c = Song2017(3, tp, 1.0, [0.6, 0.6])
    p = Song2017(3, tp, 1.0, [0.6, 0.6], reading="printed")
    assert c.exponent == -4 and p.exponent == 4
    uc, up = abs(c.compute(tp - 0.05, x).u), abs(p.compute(tp - 0.05, x).u)
    assert up > 2e7 * uc          # measured 1.4e8
    with pytest.raises(ValueError, match=r"song2017\.reading: must be one of"):
        Song2017(3, tp, 1.0, [0.6, 0.6], reading="other")
    with pytest.raises(ValueError, match=r"song2017\.gains: must have length 2"):
        Song2017(3, tp, 1.0, [0.6])
    with pytest.raises(ValueError, match=r"song2017\.k: must be > 0"):
        Song2017(3, tp, 0.0, [0.6, 0.6])
    with pytest.raises(ValueError, match="order"):
        Song2017(1, tp, 1.0, [])


def test_song_phases_and_batch(seed):
    rng = np.random.default_rng(seed)
    law = Song2017(3, 6.2, 1.0, [0.6, 0.6], freeze_before=1.0, switch_before=0.01)
    X = rng.normal(size=(3, 5))
    for t in (0.0, 4.0, 5.5, 6.195, 7.0):
        ub = law.compute_batch(t, X)
        us = [law.compute(t, tuple(X[:, j])).u for j in range(5)]
        # measured: identical; numpy's pow/exp against math's may differ by a few ulp
        np.testing.assert_allclose(ub, us, rtol=1e-14, atol=1e-15)
    assert law.compute(5.0, (1, 0, 0)).phase == PHASE_PRESCRIBED
    assert law.compute(6.2, (1, 0, 0)).phase == PHASE_POST
    assert law.compute(6.2, (1, 0, 0)).u == 0.0       # no post-tp law in the paper
    # frozen: mu0 stops growing at tp - 1 s
    assert law.compute(5.5, (1, 0, 0)).u == law.compute(5.9, (1, 0, 0)).u

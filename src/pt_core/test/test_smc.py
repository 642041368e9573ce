"""Prescribed-time sliding mode: Theorem 3 (eqs. 34-36) and the Remark 6 post-tp law.

* the sliding variable s = x_n + phi_{n-1} equals the independent mpmath recursion;
* along the closed loop with the matched disturbance F:
  ds/dt = -dbar sign(s) - k mu h(s) + F before tp (so D+|s| <= -k mu h(|s|) when
  dbar >= |F|), and ds/dt = -dbar sign(s) + F after (Remark 6);
* parameter rules (dbar, l, k), boundary layer, batch evaluation.
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest

from pt_core.hfunc import h_scalar
from pt_core.plant import Disturbance
from pt_core.schedule import PHASE_POST, PHASE_PRESCRIBED
from pt_core.smc import PTSlidingMode, default_l_gains



def _law(n=2, tp=2.0, **kw):
    args = dict(k=n + 1.0, h_a=1.0, h_b=1.0, dbar=[0.03, 0.03] + [0.0] * (n - 1), l=None)
    args.update(kw)
    return PTSlidingMode(n, tp, **args)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_surface_is_xn_plus_phi_n_minus_1(n, mp_ref, seed):
    rng = np.random.default_rng(seed + n)
    tp, k, a, b = 3.0, n + 1.5, 1.3, 0.6
    law = _law(n, tp, k=k, h_a=a, h_b=b)
    for t in (0.0, 1.7, 2.9):
        x = rng.uniform(-2, 2, n)
        zr, _, _ = mp_ref(n, 1, k, a, b, tp).evaluate(t, x.tolist())
        # measured 7.6e-16 relative (seeds 1-3: at most 8.8e-16)
        assert law.surface(t, tuple(x)) == pytest.approx(float(zr[-1]), rel=8e-15, abs=1e-300)


@pytest.mark.parametrize("n", [2, 3])
def test_sliding_dynamics_theorem3(n, mp_ref, seed):
    """ds/dt along the closed loop (u from the law, F = Example 3's disturbance for n = 2,
    a sinusoid otherwise) equals -dbar sign(s) - k mu h(s) + F; mpmath derivative of
    s(t + e, x + e f(x, u, t)).
    """
    rng = np.random.default_rng(seed + 7 * n)
    tp, k, a, b = 2.0, n + 1.0, 1.0, 0.5
    dbar = [0.05, 0.03] + [0.01] * (n - 1)
    law = _law(n, tp, k=k, h_a=a, h_b=b, dbar=dbar)
    dist = Disturbance("example3") if n == 2 else Disturbance("sinusoids", [0.02], [3.0], [0.4])
    ref = mp_ref(n, 1, k, a, b, tp)
    for t in (0.3, 1.2, 1.9):
        x = rng.uniform(-1.5, 1.5, n)
        out = law.compute(t, tuple(x))
        assert out.phase == PHASE_PRESCRIBED
        F = float(dist(t, x))
        f = np.append(x[1:], out.u + F)
        with mp.workdps(ref.dps):
            e = mp.mpf("1e-15")

            def s_at(sig):
                xs = [mp.mpf(xi) + sig * mp.mpf(fi) for xi, fi in zip(x, f)]
                return ref.evaluate(mp.mpf(t) + sig, xs)[0][-1]
            ds = float((s_at(e) - s_at(-e)) / (2 * e))
        s = law.surface(t, tuple(x))
        mu = 1.0 / (tp - t)
        expect = -law.bound(x) * np.sign(s) - k * mu * h_scalar(s, a, b)[0] + F
        # u is a double: measured 2.0e-16 max(1, |u|) (seeds 1-3: at most 2.9e-16)
        assert ds == pytest.approx(expect, rel=0, abs=2e-15 * max(1.0, abs(out.u)))
        # Theorem 3's inequality D+|s| <= -k mu h(|s|), since dbar >= |F| here: it holds
        # by a margin of at least 0.039 (dbar - |F|), no slack needed
        assert abs(F) <= law.bound(x)
        assert np.sign(s) * ds <= -k * mu * h_scalar(abs(s), a, b)[0]


def test_remark6_post_tp_law(seed):
    """After tp: s = x_n + sum l_i x_i, u = -dbar sign(s) - sum l_i x_{i+1}, hence
    ds/dt = -dbar sign(s) + F (exact: s is linear in x).
    """
    rng = np.random.default_rng(seed)
    n, tp = 3, 2.0
    l = [2.0, 3.0]  # noqa: E741 - s^2 + 3 s + 2 = (s + 1)(s + 2)
    law = _law(n, tp, l=l, dbar=[0.05, 0.1, 0.0, 0.2])
    for t in (tp, tp + 0.5, 50.0):
        x = rng.uniform(-1, 1, n)
        out = law.compute(t, tuple(x))
        s = x[2] + l[0] * x[0] + l[1] * x[1]
        assert out.phase == PHASE_POST and out.mu == 0.0
        assert law.surface(t, tuple(x)) == pytest.approx(s, rel=1e-15)
        dbar = 0.05 + 0.1 * abs(x[0]) + 0.2 * abs(x[2])
        assert law.bound(x) == pytest.approx(dbar, rel=1e-15)          # measured: identical
        assert out.u == pytest.approx(-dbar * np.sign(s) - l[0] * x[1] - l[1] * x[2],
                                      rel=1e-15)                        # measured: identical
        F = 0.04
        ds = (out.u + F) + l[0] * x[1] + l[1] * x[2]   # d/dt (x3 + l1 x1 + l2 x2)
        # measured 8.9e-16 (the sum cancels to -dbar sign(s) + F)
        assert ds == pytest.approx(-dbar * np.sign(s) + F, rel=8e-15)


def test_boundary_layer_and_saturation(seed):
    law_bl = _law(2, 2.0, boundary_layer=0.1)
    law = _law(2, 2.0)
    # post-tp s = x2 + x1 = 0.02: sign -> 1, sat -> 0.2
    x = (0.01, 0.01)
    db = law.bound(x)
    assert law.compute(3.0, x).u == pytest.approx(-db - 0.01, rel=1e-15)        # identical
    assert law_bl.compute(3.0, x).u == pytest.approx(-db * 0.2 - 0.01, rel=2e-15)  # 2.2e-16
    big = _law(2, 2.0, u_max=0.1)
    out = big.compute(0.5, (3.0, -1.0))
    assert abs(out.u) == 0.1 and abs(out.u_raw) > 0.1 and out.saturated
    # s = 0 exactly: sign(0) = 0
    assert law.compute(3.0, (0.0, 0.0)).u == 0.0


def test_compute_batch_matches_compute(seed):
    rng = np.random.default_rng(seed)
    for bl in (0.0, 0.05):
        law = _law(3, 2.0, boundary_layer=bl, freeze_before=0.01, switch_before=0.001)
        X = rng.normal(size=(3, 8))
        for t in (0.0, 1.0, 1.995, 1.9995, 2.5):
            # numpy against math: measured 2.5e-16 relative (|u| up to 2e6 near tp)
            np.testing.assert_allclose(law.compute_batch(t, X),
                                       [law.compute(t, tuple(X[:, j])).u for j in range(8)],
                                       rtol=1e-14, atol=1e-15)


def test_default_l_is_binomial_and_hurwitz():
    assert default_l_gains(2) == [1.0]
    assert default_l_gains(4) == [1.0, 3.0, 3.0]      # (s + 1)^3
    for n in range(2, 8):
        l = default_l_gains(n)  # noqa: E741 - Remark 6 calls them l
        roots = np.roots([1.0] + l[::-1])
        # a root of multiplicity n - 1 <= 6: np.roots resolves it to ~eps^(1/6); measured 3.4e-3
        np.testing.assert_allclose(roots, -1.0, atol=1e-2)
        _law(n, 2.0, l=l)


@pytest.mark.parametrize("kw,match", [
    ({"dbar": [0.03, 0.03]}, r"smc\.dbar: must have length 3"),
    ({"dbar": [0.03, -0.01, 0.0]}, r"smc\.dbar: .*must be >= 0"),
    ({"l": [1.0, 2.0]}, r"smc\.l: must have length 1"),
    ({"l": [-1.0]}, r"smc\.l: .*Hurwitz"),
    ({"k": 2.0}, r"smc\.k: must be > order n = 2"),
    ({"k": -1.0}, r"smc\.k: must be > 0"),
    ({"h_a": 1.0, "h_b": 2.0}, r"smc\.h_b"),
    ({"boundary_layer": -0.1}, r"smc\.boundary_layer: must lie in \[0, 1e\+06\]"),
    ({"switch_before": 2.0}, r"guard\.switch_before: must be < tp"),
    ({"freeze_before": -0.1}, r"guard\.freeze_before: must lie in \[0, 1e\+09\]"),
])
def test_invalid_parameters(kw, match):
    with pytest.raises(ValueError, match=match):
        _law(2, 2.0, **kw)


def test_non_hurwitz_l_higher_order():
    with pytest.raises(ValueError, match=r"smc\.l: .*Hurwitz"):
        _law(3, 2.0, l=[1.0, -0.5])                    # s^2 - 0.5 s + 1
    with pytest.raises(ValueError, match=r"smc\.l"):
        _law(3, 2.0, l=[0.0, 1.0])                     # s^2 + s: root at 0


def test_low_gain_needs_override():
    with pytest.raises(ValueError, match=r"smc\.k"):
        _law(3, 2.0, k=2.5)
    law = _law(3, 2.0, k=2.5, allow_low_gain=True)
    assert math.isfinite(law.compute(0.5, (0.1, 0.2, 0.3)).u)

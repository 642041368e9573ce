"""Lemma 1 as used in the proof of Theorem 1, and what it implies for large x0.

With W = ||z|| / sqrt(n) and k' = k / n the proof shows dW/dt <= -(k'/(tp - t)) h(W),
and Lemma 1 then gives

    e^{aW} - e^{-bW} <= C1 (tp - t)^{k'},   C1 = (e^{aW0} - e^{-bW0}) / tp^{k'}.

Tests: the bound holds along continuous references; for n = 1 it is an equality
(z1 = x1, dz/dt = -k mu h(z)); the time at which the bound guarantees W <= eps is
tp - t ~ exp(-a W0 / k'), i.e. it moves to tp exponentially in a W0 / k' (closed form vs
numerical inversion, and measured on simulated n = 1 loops); and with a = b = 1 the
measured convergence of Example 1 moves towards tp as x0 grows.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pt_core.jet import chain_function
from pt_core.simulate import simulate_continuous


def _W_series(tr, n, k, a, b, tp):
    cf = chain_function(n, 1)
    return np.array([np.linalg.norm(cf.scalar(1.0 / (tp - t), tuple(x), k, a, b)[0])
                     for t, x in zip(tr.t, tr.x)]) / math.sqrt(n)


def _grid(tp, frac_end=0.999, m=300):
    """Uniform on [0, 0.9 tp], then log-spaced towards frac_end * tp."""
    head = np.linspace(0.0, 0.9 * tp, m)
    tail = tp - np.logspace(math.log10(0.1 * tp), math.log10((1 - frac_end) * tp), m // 2)
    return np.unique(np.concatenate([head, tail]))


CASES = [
    # n, x0, k, a, b, tp
    (3, [-1.0, 0.0, 1.0], 6.0, 1.0, 1.0, 6.0),        # Example 1
    (3, [-30.0, 0.0, 30.0], 6.0, 1.0, 1.0, 6.0),      # Example 1, x0 x 30 (saturated)
    (2, [2.0, -1.0], 3.5, 2.0, 0.5, 2.0),
    (4, [0.5, -1.0, 2.0, 0.3], 6.0, 1.0, 0.3, 3.0),
]


@pytest.mark.parametrize("n,x0,k,a,b,tp", CASES)
def test_bound_holds_along_reference(n, x0, k, a, b, tp, make_cfg, lemma1):
    cfg = make_cfg(n, x0, {"law": "ntv", "tp": tp, "ntv.k": k, "ntv.h_a": a, "ntv.h_b": b,
                           "guard.freeze_before": 0.0})
    te = _grid(tp)
    tr = simulate_continuous(cfg, te[-1], t_eval=te)
    W = _W_series(tr, n, k, a, b, tp)
    kp = k / n
    W0 = W[0]
    lhs = lemma1.g(W, a, b)
    rhs = lemma1.rhs(tr.t, W0, a, b, kp, tp)
    # measured: lhs <= rhs at every point without any slack (equality at t = 0); the factor
    # allows for round-off only
    assert np.all(lhs <= rhs * (1 + 1e-15)), np.max(lhs / rhs)
    # equivalently W(t) <= the inverse of the bound (second, independent evaluation; brentq
    # at rtol 1e-14); measured: W <= Wb without slack
    Wb = lemma1.W_bound(tr.t[::25], W0, a, b, kp, tp)
    assert np.all(W[::25] <= Wb * (1 + 1e-13))
    # the bound is attained at t = 0 and is not vacuous later on
    assert lhs[0] == pytest.approx(rhs[0], rel=1e-15)       # measured: identical
    mid = np.argmin(np.abs(tr.t - 0.5 * tp))
    assert lhs[mid] > 7e-3 * rhs[mid]          # measured at least 0.067 (n = 4)


def _order1_cfg(make_cfg, x0, k, a, b, tp):
    return make_cfg(1, [x0], {"law": "ntv", "tp": tp, "ntv.k": k, "ntv.h_a": a, "ntv.h_b": b,
                              "guard.freeze_before": 0.0})


@pytest.mark.parametrize("x0", [3.0, -3.0])
def test_order_one_bound_is_exact(x0, make_cfg, lemma1):
    """n = 1, z1 = x1 > 0: d/dt (e^{az} - e^{-bz}) = -k mu (e^{az} - e^{-bz}) exactly, so the
    bound is an equality.  For x1 < 0 the same holds for y = -x1 with a and b swapped, and
    the (a, b) bound is then strict (Property 1, a > b).
    """
    k, a, b, tp = 2.5, 1.5, 0.5, 2.0
    tr = simulate_continuous(_order1_cfg(make_cfg, x0, k, a, b, tp), 0.99 * tp,
                             t_eval=_grid(tp, 0.99), rtol=1e-12, atol=1e-15)
    W = np.abs(tr.x[:, 0])
    W0 = abs(x0)
    keep = W > 1e-9
    if x0 > 0:
        np.testing.assert_allclose(lemma1.g(W, a, b)[keep],
                                   lemma1.rhs(tr.t, W0, a, b, k, tp)[keep],
                                   rtol=8e-12)      # measured 8.1e-13 (Radau, rtol 1e-12)
    else:
        np.testing.assert_allclose(lemma1.g(W, b, a)[keep],
                                   lemma1.rhs(tr.t, W0, b, a, k, tp)[keep],
                                   rtol=6e-11)      # measured 6.5e-12
        ratio = lemma1.g(W, a, b)[keep] / lemma1.rhs(tr.t, W0, a, b, k, tp)[keep]
        # strict after t = 0 (measured at most 0.985), identical at t = 0
        assert np.all(ratio[1:] < 1.0) and ratio[0] == pytest.approx(1.0, rel=1e-15)


def test_predicted_time_moves_to_tp_exponentially(lemma1):
    """tp - t(W <= eps) = tp (g(eps)/g(W0))^{1/k'} ~ tp g(eps)^{1/k'} e^{-a W0/k'}:
    closed form vs numerical inversion of the bound.
    """
    a, b, k, n, tp, eps = 1.0, 1.0, 6.0, 3, 6.0, 1e-3
    kp = k / n
    W0s = np.array([10.0, 20.0, 40.0, 80.0])
    rest = np.array([lemma1.rest_to(eps, W0, a, b, kp, tp) for W0 in W0s])
    # at the predicted time the inverted bound is eps (independent evaluation); t = tp - r
    # carries a rounding error of up to ulp(tp) / 2, which moves W by ~(k'/a) ulp(tp) / r,
    # so the agreement worsens as r -> 0.  Measured: 4.0e-13 (W0 = 10), 3.4e-11 (W0 = 20)
    tol = {10.0: 4e-12, 20.0: 3e-10}
    for W0, r in zip(W0s, rest):
        if r > 1e-8 * tp:
            assert lemma1.W_bound([tp - r], W0, a, b, kp, tp)[0] == pytest.approx(
                eps, rel=tol[W0])
        else:  # the guarantee lies within float resolution of tp: useless in practice
            assert W0 >= 40
    assert np.all(np.diff(rest) < 0)
    slope = np.diff(np.log(rest)) / np.diff(W0s)
    np.testing.assert_allclose(slope, -a / kp, rtol=2e-9)       # measured 2.1e-10
    asym = tp * lemma1.g(eps, a, b) ** (1 / kp) * np.exp(-a * W0s / kp)
    np.testing.assert_allclose(rest, asym, rtol=1e-8)           # measured 1.0e-9


def test_order_one_convergence_time_measured(make_cfg, lemma1):
    """Simulated n = 1 loops: tp - t_c shrinks by e^{-a dW0 / k} per step dW0 of x0."""
    k, a, b, tp, eps = 2.0, 1.0, 1.0, 1.0, 1e-3
    W0s = [4.0, 8.0, 12.0]
    rest = []
    for W0 in W0s:
        pred = lemma1.time_to(eps, W0, a, b, k, tp)
        te = np.unique(np.concatenate([np.linspace(0, 0.9 * tp, 50),
                                       pred + (tp - pred) * np.linspace(-0.5, 0.5, 201)]))
        te = te[te < tp]
        tr = simulate_continuous(_order1_cfg(make_cfg, W0, k, a, b, tp), te[-1], t_eval=te,
                                 rtol=1e-12, atol=1e-15)
        x = tr.x[:, 0]
        i = int(np.nonzero(x <= eps)[0][0])
        # interpolate the crossing in log x
        t_c = np.interp(math.log(eps), [math.log(x[i]), math.log(x[i - 1])], [tr.t[i], tr.t[i - 1]])
        # n = 1: the bound is exact, so the crossing is the prediction (t_eval holds it):
        # measured at most 1.4e-13 (tp - pred)
        assert t_c == pytest.approx(pred, abs=1e-12 * (tp - pred))
        rest.append(tp - t_c)
    ratios = np.array(rest[1:]) / np.array(rest[:-1])
    np.testing.assert_allclose(ratios, math.exp(-a * 4.0 / k), rtol=1.5e-3)   # measured 1.7e-4


def test_example1_large_x0_converges_late(make_cfg, lemma1):
    """a = b = 1 (Example 1): the measured time at which W <= eps moves towards tp as x0
    grows, is never later than Lemma 1 predicts, and ||x(0.99 tp)|| grows with x0.
    """
    n, k, a, tp, eps = 3, 6.0, 1.0, 6.0, 1e-4
    te = _grid(tp, 0.9995, 400)
    t_meas, t_pred, n99 = [], [], []
    for s in (1.0, 10.0, 30.0):
        cfg = make_cfg(n, [-s, 0.0, s], {"law": "ntv", "tp": tp, "ntv.k": k,
                                         "guard.freeze_before": 0.0})
        tr = simulate_continuous(cfg, te[-1], t_eval=te)
        W = _W_series(tr, n, k, a, a, tp)
        t_meas.append(tr.t[np.nonzero(W <= eps)[0][0]])
        t_pred.append(lemma1.time_to(eps, W[0], a, a, k / n, tp))
        n99.append(np.linalg.norm(tr.x[np.argmin(np.abs(tr.t - 0.99 * tp))]))
    assert np.all(np.diff(t_meas) > 0) and np.all(np.diff(t_pred) > 0)
    assert all(m <= p for m, p in zip(t_meas, t_pred))
    assert n99[0] < 1e-7 and n99[2] > 0.2        # measured 1.4e-8, 1.65
    assert np.all(np.diff(n99) > 0)
    print("Ex. 1, a = b = 1, x0 x (1, 10, 30): W <= 1e-4 at", np.round(t_meas, 4),
          "Lemma 1 bound", np.round(t_pred, 4), "||x(0.99 tp)||", n99)


def test_bounded_h_does_not_bound_u():
    """The bound 1/a caps Gamma = k mu H(z) only: for x0 = [0, 0, x3] (Example 1's law,
    n = 3) u = -2 k mu x3 - k mu h(x3) exactly, so |u| >= 2 k mu |x3| for every a, whereas
    for x0 = [x1, 0, 0] a larger a does shrink u(0) (Remark 4).
    """
    from pt_core.hfunc import h_scalar
    from pt_core.ntv import NTVStateFeedback
    k, tp, t = 6.0, 6.0, 0.0
    km = k / (tp - t)
    u_x1 = []
    for a in (0.01, 0.1, 1.0, 3.0, 10.0):
        law = NTVStateFeedback(3, [0.0] * 3, k, a, a, tp=tp)
        for x3 in (1.0, -10.0, 100.0):
            u = law.compute(t, (0.0, 0.0, x3)).u
            # measured: identical
            assert u == pytest.approx(-2 * km * x3 - km * h_scalar(x3, a, a)[0], rel=1e-15)
            assert abs(u) >= 2 * km * abs(x3)
        u_x1.append(abs(law.compute(t, (100.0, 0.0, 0.0)).u))
    # measured 193 (a = 0.01) down to 0.225 (a = 10)
    assert np.all(np.diff(u_x1) < 0) and u_x1[-1] < 1.0 < 100.0 < u_x1[0]

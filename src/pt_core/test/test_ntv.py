"""Theorem 1 (NTV state feedback) with the Remark 3 switch and the sampled-data guard.

* PT-GUAS (r = 1): n = 2..6, initial conditions over five orders of magnitude,
  ||x|| < 1e-6 by 0.99 tp in the continuous reference; a, b chosen per initial
  condition so that the Lemma 1 bound ends the saturated phase early (h <= 1/a
  makes a saturated z_i fall only like (k/a) ln(tp/(tp - t)));
* the 1 kHz sampled loop converges to the continuous reference at first order in
  the sample period (zero-order hold), and its Richardson extrapolation agrees
  with the reference to 1e-6;
* law structure (u = -a.x - phi_n, Remark 3 post-tp law, batch = scalar,
  actuator limit) and the guard of every law of the registry with a tp near the singular
  time (each from its examples).
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from pt_core.config import build_controller
from pt_core.jet import chain_function
from pt_core.nodes import resolve_params
from pt_core.ntv import NTVStateFeedback
from pt_core.registry import LAWS
from pt_core.schedule import (MU_HARD_CAP, PHASE_ASYMPTOTIC, PHASE_POST, PHASE_PRESCRIBED,
                              PhaseSchedule)
from pt_core.simulate import simulate_continuous, simulate_sampled

TP = 5.0


def _W(n, t, x, k, a, b, tp):
    z = chain_function(n, 1).scalar(1.0 / (tp - t), tuple(x), k, a, b)[0]
    return float(np.linalg.norm(z) / math.sqrt(n))


def lemma1_shape(n, x0, k, tp, lemma1):
    """a (b = a/2) with a W0 <= k'/2, and the Lemma 1 time at which W <= 1e-3 W0."""
    kp = k / n
    a = 1.0
    for _ in range(60):
        W0 = _W(n, 0.0, x0, k, a, a / 2, tp)
        if a * W0 <= kp / 2:
            break
        a /= 2
    b = a / 2
    t_conv = lemma1.time_to(1e-3 * W0, W0, a, b, kp, tp)
    return a, b, W0, t_conv


def _x0(n, scale, rng):
    v = rng.uniform(-1.0, 1.0, n)
    return scale * v / np.max(np.abs(v))


CASES = [(n, s) for n in range(2, 7) for s in (1e-3, 1.0, 1e2)]
# ||x(0.99 tp)|| / max|x0| of the continuous reference, per n (any scale): 10x the largest
# value measured over the suite's seed and seeds 1-3 (3.0e-10, 5.8e-12, 7.5e-13, 1.1e-13,
# 6.4e-14 for n = 2..6); "< 1e-6", the claim of Theorem 1's test, holds with room to spare
THM1_NX_END = {2: 3e-9, 3: 6e-11, 4: 8e-12, 5: 1e-12, 6: 6e-13}


@pytest.mark.parametrize("n,scale", CASES)
def test_theorem1_prescribed_time_convergence(n, scale, make_cfg, lemma1, seed):
    rng = np.random.default_rng(seed + 17 * n + int(math.log10(scale) + 5))
    x0 = _x0(n, scale, rng)
    k = 2.0 * n + 2.0
    a, b, W0, t_conv = lemma1_shape(n, x0, k, TP, lemma1)
    # precondition from Lemma 1: the bound guarantees W <= 1e-3 W0 before 0.99 tp
    assert t_conv < 0.99 * TP, (a, W0, t_conv)
    cfg = make_cfg(n, x0, {"law": "ntv", "tp": TP, "ntv.k": k, "ntv.h_a": a, "ntv.h_b": b},
                   duration=TP)
    te = np.linspace(0.0, 0.99 * TP, 100)
    tr = simulate_continuous(cfg, te[-1], t_eval=te)
    nx = np.linalg.norm(tr.x, axis=1)
    assert np.all(np.isfinite(tr.u))
    assert nx[-1] < THM1_NX_END[n] * scale, (n, scale, nx[-1])
    # W = ||z|| / sqrt(n) never increases (dW/dt = -(k mu / nW) sum z_i h(z_i) <= 0)
    W = np.array([_W(n, t, x, k, a, b, TP) for t, x in zip(tr.t, tr.x)])
    # up to round-off: measured increases of at most 8.5e-16 (W + W0), 3.3e-15 over seeds 1-3
    assert np.all(np.diff(W) <= 2e-14 * (W[:-1] + W0))
    assert W[0] == pytest.approx(W0, rel=1e-15)     # measured: identical


@pytest.mark.parametrize("n,scale", [(n, 1.0) for n in range(2, 7)] + [(6, 1e2)])
def test_sampled_loop_converges_to_reference(n, scale, make_cfg, rate_variant, lemma1, seed):
    """1 kHz ZOH loop vs continuous reference on [0, 0.99 tp].

    The zero-order hold makes the sampled loop first order in Ts (measured: relative error
    4e-4 (n = 2) to 5e-3 (n = 6) at 1 kHz), so the loop is compared through Richardson
    extrapolation: err(1 kHz) ~ 2 err(2 kHz) ~ 4 err(4 kHz), and the extrapolated value
    (8 x_4k - 6 x_2k + x_1k) / 3, which removes the Ts and Ts^2 terms, agrees with the
    reference to 1e-6 (relative to max ||x||, at least 1); measured 5e-11 (n = 2) to 3e-8
    (n = 6), bounded per n below.
    """
    rng = np.random.default_rng(seed + 17 * n + int(math.log10(scale) + 5))
    x0 = _x0(n, scale, rng)
    k = 2.0 * n + 2.0
    a, b, _, _ = lemma1_shape(n, x0, k, TP, lemma1)
    cfg = make_cfg(n, x0, {"law": "ntv", "tp": TP, "ntv.k": k, "ntv.h_a": a, "ntv.h_b": b},
                   duration=TP)
    te = np.arange(0, 4951, 10) / 1000.0            # common samples of both rates, <= 0.99 tp
    ref = simulate_continuous(cfg, te[-1], t_eval=te)
    s1 = simulate_sampled(cfg, te[-1])
    s2 = simulate_sampled(rate_variant(cfg, 2000.0), te[-1])
    s4 = simulate_sampled(rate_variant(cfg, 4000.0), te[-1])
    assert np.allclose(s1.t[::10], te, rtol=0, atol=1e-12)
    x1 = s1.x[np.round(te * 1000).astype(int)]
    x2 = s2.x[np.round(te * 2000).astype(int)]
    x4 = s4.x[np.round(te * 4000).astype(int)]
    scale_x = max(1.0, float(np.max(np.linalg.norm(ref.x, axis=1))))
    e1, e2, e4 = (np.max(np.abs(xx - ref.x)) / scale_x for xx in (x1, x2, x4))
    er = np.max(np.abs((8 * x4 - 6 * x2 + x1) / 3 - ref.x)) / scale_x
    print(f"n={n} x0 scale {scale:g}: rel. err 1 kHz {e1:.2e}, 2 kHz {e2:.2e}, "
          f"4 kHz {e4:.2e}, Richardson {er:.2e}")
    assert e1 < 1e-2                                        # measured at most 5.3e-3
    assert 1.97 < e1 / e2 < 2.03 and 1.97 < e2 / e4 < 2.03  # measured 1.998 to 2.003
    # 10x the largest value over the suite's seed and seeds 1, 2:
    # measured at most 5.3e-11, 3.1e-10, 3.9e-9, 1.3e-8, 4.0e-8 for n = 2..6
    assert er < {2: 5e-10, 3: 3e-9, 4: 3e-8, 5: 1e-7, 6: 3e-7}[n]
    # and the sampled loop itself has converged by 0.99 tp: measured at most 4.6e-10,
    # 2.4e-12, 3.9e-12, 2.3e-12, 1.4e-11 (relative to max(1, scale)) for n = 2..6
    final = {2: 5e-9, 3: 3e-11, 4: 3e-11, 5: 2e-11, 6: 1e-10}[n]
    assert np.linalg.norm(x1[-1]) < final * max(1.0, scale)


# --------------------------------------------------------------------------- law structure

def test_law_is_minus_ax_minus_phi_n(seed):
    rng = np.random.default_rng(seed)
    n, tp, k, ha, hb = 4, 3.0, 5.5, 1.2, 0.7
    asys = rng.uniform(-2, 2, n)
    law = NTVStateFeedback(n, asys, k, ha, hb, r=1, tp=tp)
    for t in (0.0, 1.0, 2.5):
        x = rng.uniform(-1, 1, n)
        _, phi, _ = chain_function(n, 1).scalar(1.0 / (tp - t), tuple(x), k, ha, hb)
        out = law.compute(t, tuple(x))
        # measured: identical
        assert out.phase == PHASE_PRESCRIBED and out.mu == pytest.approx(1.0 / (tp - t), rel=1e-15)
        assert out.u == pytest.approx(-asys @ x - phi[-1], rel=1e-15)
        assert out.u == out.u_raw and not out.saturated


def test_remark3_post_tp_law_and_k_post(seed):
    """From the switch time on, u is the r = 0 law with gain k_post (Remark 3)."""
    rng = np.random.default_rng(seed)
    n, tp = 3, 6.0
    asys = [0.5, -0.2, 0.1]
    law = NTVStateFeedback(n, asys, 6.0, 1.0, 1.0, r=1, tp=tp, k_post=1.7, switch_before=0.05)
    post = NTVStateFeedback(n, asys, 1.7, 1.0, 1.0, r=0)
    for t in (tp - 0.05, tp, tp + 3.0, 1e4):
        x = tuple(rng.uniform(-1, 1, n))
        out = law.compute(t, x)
        assert out.phase == PHASE_POST and out.mu == 0.0
        assert out.u == pytest.approx(post.compute(t, x).u, rel=1e-15)     # measured: identical
    assert post.compute(0.0, x).phase == PHASE_ASYMPTOTIC


def test_compute_batch_matches_compute(seed):
    rng = np.random.default_rng(seed)
    n, tp = 3, 6.0
    law = NTVStateFeedback(n, [0.1, 0.2, 0.3], 6.0, 1.0, 0.5, r=1, tp=tp, freeze_before=0.01,
                           switch_before=0.002)
    X = rng.normal(size=(n, 9))
    for t in (0.0, 3.0, tp - 0.005, tp - 0.001, tp + 1.0):
        ub = law.compute_batch(t, X)
        us = [law.compute(t, tuple(X[:, j])).u for j in range(X.shape[1])]
        # numpy against math: measured 6.1e-16 relative (|u| up to 6e6 near tp)
        np.testing.assert_allclose(ub, us, rtol=6e-15, atol=1e-15)
    gl = NTVStateFeedback(n, [0.0] * 3, 0.5, 0.01, 0.01, r=0)
    np.testing.assert_allclose(gl.compute_batch(1.0, X),
                               [gl.compute(1.0, tuple(X[:, j])).u for j in range(9)],
                               rtol=1e-14)      # measured: identical (numpy's exp: a few ulp)


def test_actuator_limit():
    law = NTVStateFeedback(3, [0, 0, 0], 6.0, 1.0, 1.0, tp=6.0, u_max=0.5)
    free = NTVStateFeedback(3, [0, 0, 0], 6.0, 1.0, 1.0, tp=6.0)
    x = (-10.0, 5.0, 3.0)
    out, ref = law.compute(1.0, x), free.compute(1.0, x)
    assert abs(ref.u) > 0.5         # the limit is active: measured 7.75
    assert out.u == math.copysign(0.5, ref.u) and out.u_raw == ref.u and out.saturated
    assert np.all(np.abs(law.compute_batch(1.0, np.array(x).reshape(3, 1) * [1, -1])) <= 0.5)


def test_low_gain_rule():
    with pytest.raises(ValueError, match=r"ntv\.k: must be > order n = 3"):
        NTVStateFeedback(3, [0, 0, 0], 3.0, 1.0, 1.0, r=1, tp=6.0)
    NTVStateFeedback(3, [0, 0, 0], 3.0, 1.0, 1.0, r=1, tp=6.0, allow_low_gain=True)
    NTVStateFeedback(3, [0, 0, 0], 0.5, 1.0, 1.0, r=0)  # r = 0 only needs k > 0
    with pytest.raises(ValueError, match=r"ntv\.k: must be > 0"):
        NTVStateFeedback(3, [0, 0, 0], 0.0, 1.0, 1.0, r=0)
    with pytest.raises(ValueError, match="tp"):
        NTVStateFeedback(3, [0, 0, 0], 6.0, 1.0, 1.0, r=1, tp=None)
    with pytest.raises(ValueError, match="system.a"):
        NTVStateFeedback(3, [0, 0], 6.0, 1.0, 1.0, r=1, tp=6.0)


# --------------------------------------------------------------------------- guard

#: The laws of the registry whose defaults have a tp (each is tested from its examples).
TIMED = [name for name, spec in LAWS.items()
         if spec.has_tp(resolve_params("controller", {"law": name}))]


def _timed_law(law_params, name: str, sb: float, fb: float, seed: int, tp: float = 2.0):
    """Law ``name`` at order 3 (or its smallest) from the first of its examples drawn with
    seeds ``seed``, ``seed + 1``, ... that has a tp, with this tp and guard.
    """
    spec = LAWS[name]
    for i in range(100):
        p = law_params(name, max(3, spec.min_order), random.Random(seed + i), tp=tp,
                            **{"guard.switch_before": sb, "guard.freeze_before": fb})
        if spec.has_tp(p):
            return build_controller(p)
    raise AssertionError(f"no example of law {name!r} with a tp in 100 draws")


GUARDS = [(0.0, 0.0), (0.0, 0.01), (0.005, 0.0), (0.005, 0.01), (0.01, 0.005)]


@pytest.mark.parametrize("sb,fb", GUARDS)
@pytest.mark.parametrize("law_name", TIMED)
def test_guard_finite_everywhere(law_name, sb, fb, seed, law_params):
    """compute() is finite at and around the singular time, long after and before 0."""
    tp = 2.0
    law = _timed_law(law_params, law_name, sb, fb, seed, tp)
    rng = np.random.default_rng(seed)
    n = law.n
    states = [tuple(rng.uniform(-1, 1, n)), tuple([1e-3] * n), tuple([0.0] * n),
              tuple(rng.uniform(-50, 50, n))]
    for t in (0.0, tp - 1e-15, tp, tp + 1e-9, 1e6, -1.0, tp - 1e-9, tp - 1e-3):
        for x in states:
            out = law.compute(t, x)
            assert math.isfinite(out.u) and math.isfinite(out.u_raw) and math.isfinite(out.mu)
            expect = PHASE_PRESCRIBED if t < tp - sb else PHASE_POST
            assert out.phase == expect, (t, out.phase)
            ub = law.compute_batch(t, np.array(x).reshape(n, 1))
            assert np.all(np.isfinite(ub))
            if fb > 0 and out.phase == PHASE_PRESCRIBED:
                assert out.mu <= 1.0 / fb                 # the cap itself, measured exact
            if fb == 0 and out.phase == PHASE_PRESCRIBED:
                assert out.mu <= MU_HARD_CAP


@pytest.mark.parametrize("law_name", TIMED)
def test_guard_switch_time_and_freeze(law_name, seed, law_params):
    """Phase switches exactly at tp - switch_before; mu is 1/(tp - t) until tp - freeze_before,
    then capped at 1/freeze_before, and the law is then evaluated as at tp - freeze_before.
    """
    tp, sb, fb = 2.0, 0.004, 0.02
    law = _timed_law(law_params, law_name, sb, fb, seed, tp)
    x = tuple(np.random.default_rng(seed).uniform(-0.1, 0.1, law.n))
    ts = tp - sb
    assert law.compute(ts - 1e-12, x).phase == PHASE_PRESCRIBED
    assert law.compute(ts, x).phase == PHASE_POST
    assert law.schedule.switch_time == ts
    assert law.compute(1.0, x).mu == pytest.approx(1.0 / (tp - 1.0), rel=1e-15)
    frozen = [law.compute(t, x) for t in (tp - fb, tp - fb / 2, tp - 0.005, ts - 1e-9)]
    for out in frozen:
        assert out.mu == pytest.approx(1.0 / fb, rel=8e-15)     # measured 8.5e-16
    # measured 5.2e-15 (song2017: |u| ~ 3e11 there)
    assert all(o.u == pytest.approx(frozen[0].u, rel=5e-14, abs=1e-12) for o in frozen)
    before = law.compute(tp - 2 * fb, x)
    assert before.mu == pytest.approx(1.0 / (2 * fb), rel=8e-15)   # measured 8.5e-16


def test_phase_schedule_rules():
    s = PhaseSchedule(6.0, 0.1, 0.05)
    # measured: identical
    assert s.switch_time == pytest.approx(5.9, rel=1e-15)
    assert s.mu_cap == pytest.approx(20.0, rel=1e-15)
    assert s.mu(5.0) == pytest.approx(1.0, rel=1e-15)
    assert s.mu(5.97) == pytest.approx(20.0, rel=1e-15)
    assert s.phase(5.89) == PHASE_PRESCRIBED and s.phase(5.9) == PHASE_POST
    s0 = PhaseSchedule(6.0)
    assert s0.mu_cap == MU_HARD_CAP and s0.mu(6.0) == MU_HARD_CAP and s0.mu(7.0) == MU_HARD_CAP
    assert s0.mu(-1.0) == pytest.approx(1.0 / 7.0, rel=1e-15)     # measured: identical
    with pytest.raises(ValueError, match=r"guard\.switch_before: must lie in \[0, 1e\+09\]"):
        PhaseSchedule(6.0, -0.1, 0.0)
    with pytest.raises(ValueError, match=r"guard\.freeze_before: must lie in \[0, 1e\+09\]"):
        PhaseSchedule(6.0, 0.0, -1e-3)
    with pytest.raises(ValueError, match=r"guard\.switch_before: must be < tp"):
        PhaseSchedule(6.0, 6.0, 0.0)
    with pytest.raises(ValueError, match=r"guard\.freeze_before: must be < tp"):
        PhaseSchedule(6.0, 0.0, 7.0)
    with pytest.raises(ValueError, match=r"tp: must be > 0"):
        PhaseSchedule(0.0)

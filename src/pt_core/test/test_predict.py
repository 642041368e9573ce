"""Latency compensation (pt_core.predict): the model predicted forward, the delay estimate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pt_core.nodes import node_specs, resolve_params
from pt_core.predict import MAX_PERIODS, ApplicationDelay, ModelPredictor


def _chain_exact(x0, u, h):
    """x_i' = x_{i+1}, x_n' = u over h: a polynomial in h (closed form)."""
    n = len(x0)
    return np.array([sum(x0[i + m] * h ** m / math.factorial(m) for m in range(n - i))
                     + u * h ** (n - i) / math.factorial(n - i) for i in range(n)])


def _ivp(a, x0, controls, dt):
    """The model x' = (J + e_n a^T) x + e_n u by solve_ivp, period by period (u held)."""
    a = np.asarray(a, float)

    def rhs(t, x, u):
        dx = np.empty_like(x)
        dx[:-1] = x[1:]
        dx[-1] = a @ x + u
        return dx

    x = np.asarray(x0, float)
    for u in controls:
        x = solve_ivp(rhs, (0.0, dt), x, args=(u,), method="DOP853", rtol=1e-13,
                      atol=1e-15).y[:, -1]
    return x


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_chain_prediction_equals_closed_form(n, seed):
    rng = np.random.default_rng(seed + n)
    for _ in range(5):
        x0 = rng.uniform(-2, 2, n)
        u = float(rng.uniform(-3, 3))
        dt = float(rng.uniform(1e-4, 0.1))
        m = int(rng.integers(1, 4))
        p = ModelPredictor([0.0] * n, dt)
        # relative error measured over seeds 0-9: 3.6e-15 (per period), 7.2e-16 (one expm)
        np.testing.assert_allclose(p.predict(x0, [u] * m), _chain_exact(x0, u, m * dt),
                                   rtol=3e-14, atol=1e-14)
        np.testing.assert_allclose(p.predict_over(x0, u, m * dt), _chain_exact(x0, u, m * dt),
                                   rtol=7e-15, atol=1e-14)


@pytest.mark.parametrize("a", [[0.0, 0.0, 1.0], [-2.0, 0.5, -1.0], [1.5, -0.3], [-4.0]])
def test_prediction_with_piecewise_controls_equals_solve_ivp(a, seed):
    """Examples' plants and an unstable one, different control per period, against DOP853."""
    rng = np.random.default_rng(seed)
    n = len(a)
    p = ModelPredictor(a, 1e-3)
    for _ in range(4):
        x0 = rng.uniform(-3, 3, n)
        controls = rng.uniform(-5, 5, int(rng.integers(1, MAX_PERIODS + 1))).tolist()
        got = p.predict(x0, controls)
        want = _ivp(a, x0, controls, 1e-3)
        # measured over seeds 0-9: 1.1e-15 relative (DOP853 at rtol 1e-13 is the limit)
        np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-14)


def test_no_controls_is_identity_and_bad_input_refused():
    p = ModelPredictor([0.0, 0.0], 1e-3)
    assert p.predict([1.0, 2.0], []) == [1.0, 2.0]
    with pytest.raises(ValueError, match="x: must have length 2"):
        p.predict([1.0], [0.0])
    with pytest.raises(ValueError, match="dt"):
        ModelPredictor([0.0], 0.0)
    with pytest.raises(ValueError, match="dt"):
        ModelPredictor([0.0], float("nan"))
    with pytest.raises(ValueError, match="h: must be"):
        p.predict_over([0.0, 0.0], 0.0, -1.0)


def _fed(est, dt, ages):
    """Feed inputs of samples 0.. with the given arrival offsets after their sample time."""
    for k, age in enumerate(ages):
        assert est.observe(k * dt, 100.0 + k * dt + age) is None


def test_delay_from_arrivals():
    dt = 1e-3
    est = ApplicationDelay(dt)
    assert est.periods(0.0, 100.0) == (None, "no_estimate")
    _fed(est, dt, [3e-4, 1e-4, 5e-4, 2e-4])       # the fastest delivery: 1e-4 after the tick
    assert est.base == pytest.approx(100.0 + 1e-4, abs=1e-12)
    t = 3 * dt
    # ready 0.2 ms after the tick of t: applied at the next tick (1 period)
    assert est.periods(t, 100.0 + t + 1e-4 + 2e-4) == (1, None)
    # ready 1.5 periods after the tick: two periods
    assert est.periods(t, 100.0 + t + 1e-4 + 1.5e-3) == (2, None)
    assert est.periods(t, 100.0 + t + 1e-4 + 10.5e-3) == (None, "late")
    assert est.periods(t, 100.0 + t - 1e-3) == (None, "negative_delay")
    assert ApplicationDelay(dt, fixed=3).periods(0.0, 0.0) == (3, None)


def test_delay_bad_inputs_counted_by_cause():
    dt = 1e-3
    est = ApplicationDelay(dt)
    _fed(est, dt, [1e-4] * 5)
    assert est.observe(4 * dt, 200.0) == "duplicate"
    assert est.observe(2 * dt, 200.0) == "out_of_order"
    assert est.observe(6 * dt, 100.0 + 6 * dt + 1e-4) is None    # a missed sample: a gap
    assert est.observe(6.5 * dt, 100.0 + 6.5 * dt) == "clock_jump"
    assert est.base == pytest.approx(100.0, abs=1e-12)           # measured again
    assert est.observe(50 * dt, 0.0) == "clock_jump"
    assert est.observe(float("nan"), 0.0) == "not_finite"


def test_delay_base_follows_a_window():
    """The tick phase drifts: the minimum is over the last ``window`` inputs only."""
    dt = 1e-3
    est = ApplicationDelay(dt, window=10)
    _fed(est, dt, [1e-4] + [5e-4] * 30)
    assert est.base == pytest.approx(100.0 + 5e-4, abs=1e-12)


def test_controller_declares_the_parameters_once():
    names = [s.name for s in node_specs("controller")]
    for name in ("latency.compensation", "latency.periods", "trigger"):
        assert names.count(name) == 1
    with pytest.raises(ValueError, match="latency.periods"):
        resolve_params("controller", {"latency.periods": MAX_PERIODS + 1})
    with pytest.raises(ValueError, match="latency.compensation"):
        resolve_params("controller", {"latency.compensation": "kalman"})

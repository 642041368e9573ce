"""The simulators (sampled-data loop, continuous reference, batch) and the metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pt_core.config import ClosedLoopConfig, build_controller, build_plant
from pt_core.metrics import compute_metrics
from pt_core.schedule import PHASE_POST, PHASE_PRESCRIBED
from pt_core.simulate import (Trajectory, last_sample_before, sample_index, sample_time,
                              simulate_batch, simulate_continuous, simulate_sampled,
                              unique_samples)

EX1 = {"law": "ntv", "tp": 1.0, "ntv.k": 6.0, "guard.freeze_before": 0.01}


def test_sampled_loop_is_zoh_with_the_plant_step(make_cfg):
    """Replaying the recorded controls through the plant reproduces the states exactly, and
    u_k is the law evaluated at (t_k, x_k).
    """
    cfg = make_cfg(3, [-1.0, 0.0, 1.0], EX1, rate_hz=200.0, duration=1.5,
                   plant={"disturbance.type": "sinusoids", "disturbance.amplitudes": [0.1],
                          "disturbance.frequencies": [2.0], "disturbance.phases": [0.3]})
    tr = simulate_sampled(cfg)
    assert tr.t.size == 301 and tr.x.shape == (301, 3)
    assert all(tr.t[k] == sample_time(k, 200.0) == k / 200.0 for k in range(301))
    plant, x0 = build_plant(cfg.plant)
    law = build_controller(cfg.controller)
    x = x0
    for k in range(300):
        assert np.array_equal(tr.x[k], x)
        out = law.compute(tr.t[k], tuple(x))
        assert tr.u[k] == out.u and tr.phase[k] == out.phase and tr.mu[k] == out.mu
        x = plant.step(x, tr.u[k], tr.t[k], 1 / 200.0)
    assert np.array_equal(tr.x[300], x)
    np.testing.assert_array_equal(tr.y, tr.x[:, 0])
    assert set(tr.phase[tr.t < 1.0]) == {PHASE_PRESCRIBED}
    assert set(tr.phase[tr.t >= 1.0]) == {PHASE_POST}
    assert tr.xhat is None


def test_sampled_loop_is_deterministic_with_noise(make_cfg):
    cfg = make_cfg(2, [1.0, 0.0], {"law": "ntv", "tp": 1.0, "ntv.k": 4.0}, duration=0.2,
                   plant={"noise.type": "gaussian", "noise.std": 0.01, "noise.seed": 5})
    a, b = simulate_sampled(cfg), simulate_sampled(cfg)
    np.testing.assert_array_equal(a.y, b.y)
    np.testing.assert_array_equal(a.x, b.x)
    assert not np.array_equal(a.y, a.x[:, 0])  # the noise is in y, not in the state feedback


def test_duration_override_and_last_sample(make_cfg):
    cfg = make_cfg(2, [1.0, 0.0], {"law": "ntv", "tp": 1.0, "ntv.k": 4.0}, duration=5.0)
    tr = simulate_sampled(cfg, duration=0.05)
    assert tr.t[-1] == 0.05 and tr.t.size == 51
    assert last_sample_before(np.array([0.0, 0.5, 1.0, 1.5]), 1.0) == 1
    assert last_sample_before(np.array([2.0, 3.0]), 1.0) == 0


@pytest.mark.parametrize("law", [EX1, {"law": "smc", "tp": 1.0, "smc.k": 4.0,
                                       "smc.dbar": [0.03, 0.03, 0.0, 0.0]},
                                 {"law": "song2017", "tp": 1.0, "guard.freeze_before": 0.2},
                                 {"law": "linear", "linear.k": 0.5}])
def test_batch_equals_single_runs(law, make_cfg, seed):
    rng = np.random.default_rng(seed)
    X0 = rng.uniform(-1, 1, (3, 4))
    plant = {"disturbance.type": "sinusoids", "disturbance.amplitudes": [0.02],
             "disturbance.frequencies": [3.0], "disturbance.phases": [0.0]}
    cfg = make_cfg(3, X0[:, 0], law, rate_hz=500.0, duration=1.2, plant=plant)
    t, xb, ub = simulate_batch(cfg, X0, record_every=10)
    assert t.size == 61 and xb.shape == (61, 3, 4) and ub.shape == (61, 4)
    np.testing.assert_allclose(t, np.arange(61) * 10 / 500.0, rtol=1e-15)  # measured: identical
    for j in range(4):
        c = make_cfg(3, X0[:, j], law, rate_hz=500.0, duration=1.2, plant=plant)
        tr = simulate_sampled(c)
        # numpy batch against the plain-float paths, relative to the run's largest value:
        # measured at most 8.9e-16 (x) and 4.6e-15 (u), ntv (other seeds: 1.1e-15, 2.6e-15)
        np.testing.assert_allclose(xb[:, :, j], tr.x[::10], rtol=0,
                                   atol=8e-15 * np.max(np.abs(tr.x)))
        np.testing.assert_allclose(ub[:, j], tr.u[::10], rtol=0,
                                   atol=4e-14 * np.max(np.abs(tr.u)))


def test_batch_rejects_output_feedback(example_path):
    from pt_core.config import ClosedLoopConfig
    cfg = ClosedLoopConfig.from_file(example_path("example2_output_feedback"))
    with pytest.raises(ValueError, match="feedback"):
        simulate_batch(cfg, np.zeros((2, 3)))


def test_continuous_reference_samples_and_switch(make_cfg):
    cfg = make_cfg(2, [1.0, -1.0], {"law": "ntv", "tp": 1.0, "ntv.k": 4.0,
                                    "guard.switch_before": 0.1, "ntv.k_post": 2.0})
    te = np.linspace(0, 1.5, 16)
    tr = simulate_continuous(cfg, 1.5, t_eval=te)
    np.testing.assert_array_equal(tr.t, te)
    assert np.all(tr.phase[tr.t < 0.9] == PHASE_PRESCRIBED)
    assert np.all(tr.phase[tr.t >= 0.9 + 1e-12] == PHASE_POST)
    # the r = 0 law after the switch: the state keeps decaying
    assert np.linalg.norm(tr.x[-1]) < np.linalg.norm(tr.x[9])
    dense = simulate_continuous(cfg, 0.5)
    assert dense.t[0] == 0.0 and dense.t[-1] == 0.5
    # the continuous u is the law at the solution
    law = build_controller(cfg.controller)
    for ti, xi, ui in zip(tr.t, tr.x, tr.u):
        assert ui == law.compute(ti, tuple(xi)).u


def _traj(t, x, u, xhat=None):
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    return Trajectory(t, x, np.asarray(u, float), x[:, 0], xhat)


def test_metrics_definitions():
    t = np.arange(0.0, 1.01, 0.1)               # 11 samples, dt = 0.1
    norm = np.array([1, 0.5, 0.2, 2e-3, 5e-4, 2e-3, 1e-4, 1e-4, 1e-5, 1e-6, 1e-7])
    x = np.column_stack([norm, np.zeros_like(norm)])
    u = np.array([-3.0, 2.0, 1.0, 0.5, 0.1, 0.1, 0.0, 0.0, 0.7, 9.0, -10.0])
    m = compute_metrics(_traj(t, x, u), tp=0.85)
    i_tp = 8                                     # last t < 0.85 is t = 0.8
    assert m["norm_x_at_tp"] == norm[i_tp]
    assert m["t_last_sample_before_tp"] == t[i_tp]
    assert m["max_abs_u"] == 3.0 and m["max_abs_u_all"] == 10.0
    # u_k held on [t_k, min(t_{k+1}, tp))
    hold = np.array([0.1] * 8 + [0.05])
    # measured 1.9e-16 (summation order)
    assert m["int_u2"] == pytest.approx(float(np.sum(u[:9] ** 2 * hold)), rel=2e-15)
    assert m["settle_time_1e-3"] == t[6]                  # below 1e-3 from t = 0.6 on
    assert m["final_norm_x"] == 1e-7 and m["finite"] is True
    assert m["samples"] == 11 and m["tp"] == 0.85
    never = compute_metrics(_traj(t, x[::-1], u), tp=None)
    assert never["settle_time_1e-3"] is None
    always = compute_metrics(_traj(t, 1e-4 * np.ones_like(x), u), tp=None)
    assert always["settle_time_1e-3"] == 0.0
    # tp = None: "before tp" is the whole run (all but the end time)
    assert never["max_abs_u"] == 9.0
    xn = x.copy()
    xn[3, 1] = np.nan
    assert compute_metrics(_traj(t, xn, u), tp=0.85)["finite"] is False


def test_metrics_with_estimate():
    t = np.arange(0.0, 1.01, 0.25)
    x = np.ones((5, 2))
    xhat = x - np.array([[1.0, 0], [0.5, 0], [0.1, 0], [0.01, 0], [0.0, 0]])
    m = compute_metrics(_traj(t, x, np.zeros(5), xhat), tp=1.0, T=0.6)
    # measured 2.8e-16: the norm of x - xhat, 1 - 0.9 in floats
    assert m["est_error_at_T"] == pytest.approx(0.1, rel=3e-15) and m["final_est_error"] == 0.0
    assert m["T"] == 0.6


def test_metrics_of_a_real_run_agree_with_the_trajectory(make_cfg):
    cfg = make_cfg(3, [-1.0, 0.0, 1.0], EX1, duration=1.5)
    tr = simulate_sampled(cfg)
    m = compute_metrics(tr, 1.0)
    nx = np.linalg.norm(tr.x, axis=1)
    pre = tr.t < 1.0
    assert m["norm_x_at_tp"] == nx[pre][-1] and m["max_abs_u"] == np.max(np.abs(tr.u[pre]))
    # measured: identical (summation order may differ: 2e-15)
    assert m["int_u2"] == pytest.approx(np.sum(tr.u[pre] ** 2) * 1e-3, rel=2e-15)
    assert math.isfinite(m["int_u2"]) and m["finite"]


@pytest.mark.parametrize("rate", [1000.0, 200.0, 333.0, 1e5])
def test_sample_index_inverts_sample_time(rate):
    """The plant node finds sample k from a control's time stamp with sample_index."""
    assert all(sample_index(sample_time(k, rate), rate) == k for k in range(0, 2_000_000, 997))


@pytest.mark.parametrize("rate", [200.0, 333.0])
def test_sample_index_of_the_duration_is_the_last_sample(make_cfg, rate):
    """The plant node ends its episode at sample_index(duration): simulate_sampled's last."""
    cfg = make_cfg(2, [1.0, 0.0], {"law": "ntv", "tp": 1.0}, rate_hz=rate, duration=0.37)
    assert simulate_sampled(cfg).t.size == sample_index(0.37, rate) + 1


def test_a_parameter_change_at_sample_j_acts_from_u_j_on(example_path):
    """``changes={j: ...}`` is what ``ros2 param set`` does to the nodes: samples before j are
    the unchanged run's, and from j on the controller is the changed law.
    """
    from pt_core.ntv import NTVStateFeedback
    cfg = ClosedLoopConfig.from_file(example_path("example1_ntv"))
    base = simulate_sampled(cfg, duration=3.0)
    j = 1234
    tr = simulate_sampled(cfg, duration=3.0, changes={j: {"controller": {"ntv.k": 8.0}}})
    np.testing.assert_array_equal(tr.u[:j], base.u[:j])
    np.testing.assert_array_equal(tr.x[:j + 1], base.x[:j + 1])   # x_j comes from u_(j-1)
    law = NTVStateFeedback(3, [0.0] * 3, 8.0, 1.0, 1.0, r=1, tp=6.0, freeze_before=0.01)
    for k in (j, j + 1, 2000):
        assert tr.u[k] == law.compute(tr.t[k], tuple(tr.x[k])).u
    assert tr.u[j] != base.u[j]
    with pytest.raises(ValueError, match="only controller and observer"):
        simulate_sampled(cfg, duration=0.01, changes={0: {"plant": {"x0": [0.0] * 3}}})
    with pytest.raises(ValueError, match=r"ntv\.k: must be > order n = 3"):
        simulate_sampled(cfg, duration=0.01, changes={0: {"controller": {"ntv.k": 2.0}}})


def test_unique_samples_keeps_the_first_copy_of_each_time_in_time_order():
    """Received out of order, a re-send (same values) and a deactivation's u = 0 (same time,
    another value): one row per time, ascending, the first copy; a sequence of rows gives
    the same as an array; ``strict`` names a time repeated with other values.
    """
    t = [0.002, 0.0, 0.001, 0.002, 0.001]
    v = [[3.0, 30.0], [1.0, 10.0], [2.0, 20.0], [3.0, 30.0], [0.0, 0.0]]
    want_t = np.array([0.0, 0.001, 0.002])
    want_v = np.array([[1.0, 10.0], [2.0, 20.0], [3.0, 30.0]])
    for values in (v, np.array(v), [tuple(r) for r in v]):
        got_t, got_v = unique_samples(t, values)
        np.testing.assert_array_equal(got_t, want_t)
        np.testing.assert_array_equal(got_v, want_v)
        assert got_v.dtype == np.float64 and got_v.shape == (3, 2)
    with pytest.raises(ValueError, match=r"t = 0\.001 received twice .* \[2\.0, 20\.0\] and "
                                         r"\[0\.0, 0\.0\]"):
        unique_samples(t, v, strict=True)
    same = unique_samples(t[:4], np.array(v[:4]), strict=True)   # a re-send is no conflict
    np.testing.assert_array_equal(same[1], want_v)
    nan = unique_samples([1.0, 1.0], [[math.nan], [math.nan]], strict=True)[1]
    assert nan.shape == (1, 1) and math.isnan(nan[0, 0])
    empty_t, empty_v = unique_samples([], np.zeros((0, 2)))
    assert empty_t.shape == (0,) and empty_v.shape == (0, 2)

"""Latency compensation (pt_core.predict): the model predicted forward, the delay estimate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pt_core.nodes import node_specs, resolve_params
from pt_core.predict import (MAX_PERIODS, AppliedControls, ApplicationDelay, ControlPlanner,
                             HeldControl, LatencyCompensator, ModelPredictor,
                             compensation_mode, held_by_stamp, observe_over)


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
    for name in ("latency.compensation", "latency.periods", "latency.plan_steps", "trigger"):
        assert names.count(name) == 1
    with pytest.raises(ValueError, match="latency.periods"):
        resolve_params("controller", {"latency.periods": MAX_PERIODS + 1})
    with pytest.raises(ValueError, match="latency.compensation"):
        resolve_params("controller", {"latency.compensation": "kalman"})


# -- the plant's report, the observer over pieces of held control --------------------------

def test_applied_controls_cover_an_interval_and_a_catch_up_gap():
    dt = 1e-3
    rep = AppliedControls(dt, keep=4)
    for k, u in ((0, 1.0), (1, 2.0), (2, 2.0), (5, 7.0)):   # 3 and 4 caught up, not published
        rep.add(k * dt, u)
    assert rep.at(1 * dt) == 2.0 and rep.at(3 * dt) is None
    # the periods of a catch-up held the control of the next published sample
    assert rep.over(0.0, 5 * dt) == [(0.0, dt, 1.0), (dt, 3 * dt, 2.0), (3 * dt, 5 * dt, 7.0)]
    assert rep.over(5 * dt, 6 * dt) == [(5 * dt, 6 * dt, 7.0)]
    assert rep.over(5 * dt, 7 * dt) is None                 # period 6: not reported yet
    rep.add(6 * dt, 8.0)                                     # keep = 4: sample 0 forgotten
    assert rep.at(0.0) is None and rep.at(6 * dt) == 8.0
    rep.add(0.0, 3.0)                                        # t restarted: a new episode
    assert rep.seen and rep.at(6 * dt) is None and rep.at(0.0) == 3.0
    rep.reset()
    assert not rep.seen and rep.over(0.0, dt) is None


def _observer(after_T="open_loop", T=0.5):
    from pt_core.observer import PrescribedTimeObserver
    return PrescribedTimeObserver(a=[0.0, 0.0], c=[1.0, 0.0], T=T, m0=3, r=[1.0, 1.0],
                                  xhat0=[0.3, -0.2], after_T=after_T, freeze_before=0.05)


def test_one_piece_is_the_lockstep_step_bit_for_bit():
    a, b = _observer(after_T="constant_gains", T=4.0), _observer(after_T="constant_gains", T=4.0)
    got = observe_over(a, [(0.1, 0.102, 0.7)], 0.1, 1.5, 0.102, 1.6)
    want = b.step(0.1, 0.102 - 0.1, 0.7, 1.5, 1.6)
    assert got.tolist() == want.tolist()


def test_pieces_of_held_control_equal_the_exact_model():
    """After T with ``open_loop`` the observer is the model x1' = x2, x2' = u (y unused):
    each piece must be integrated with its own control; the closed form is the reference
    (RK4 is exact on the quadratic of a held control).
    """
    obs = _observer()
    obs.reset([0.3, -0.2])
    pieces = [(1.0, 1.001, 2.0), (1.001, 1.003, -5.0), (1.003, 1.004, 0.5)]
    got = observe_over(obs, pieces, 1.0, 0.0, 1.004, 0.0)
    x = np.array([0.3, -0.2])
    for start, end, u in pieces:
        x = _chain_exact(x, u, end - start)
    np.testing.assert_allclose(got, x, rtol=1e-13, atol=1e-15)   # measured 5.6e-17


def test_held_by_stamp_is_the_newest_control_a_period_before():
    dt = 1e-3
    recent = [(0.0, 1.0), (1e-3, 2.0), (2e-3, 3.0)]
    assert held_by_stamp(recent, 2e-3, dt, 9.0) == 2.0
    assert held_by_stamp(recent, 0.0, dt, 9.0) == 9.0        # none stamped early enough
    assert held_by_stamp([], 0.0, dt, None) == 0.0


# -- the controller's compensation ---------------------------------------------------------

def _compensator(settle=1, fixed=0):
    comp = LatencyCompensator([0.0, 0.0], 1e-3, fixed, settle)
    for k in range(5):                      # arrivals 0.1 ms after each tick: base 100.0001
        assert comp.arrived(k * 1e-3, 100.0 + k * 1e-3 + 1e-4) is None
    return comp


def _at(m: int, t: float) -> float:
    """A monotonic time at which a control from sample t acts m periods later."""
    return 100.0 + 1e-4 + t + (m - 0.5) * 1e-3


def test_horizon_changes_only_after_settle_equal_measurements():
    comp = _compensator(settle=3)
    t = 4e-3
    assert comp.predict(t, [1.0, 0.0], _at(1, t)).cause == "settling"
    assert comp.predict(t, [1.0, 0.0], _at(1, t)).cause == "settling"
    assert comp.predict(t, [1.0, 0.0], _at(1, t)).periods == 1     # third 1 in a row
    for _ in range(2):                                             # two 2s: still 1
        assert comp.predict(t, [1.0, 0.0], _at(2, t)).periods == 1
    assert comp.predict(t, [1.0, 0.0], _at(2, t)).periods == 2     # the third 2
    fixed = _compensator(settle=50, fixed=3)
    assert fixed.predict(t, [1.0, 0.0], _at(1, t)).periods == 3    # a fixed m at once


def test_prediction_starts_from_the_reported_control_then_the_controls_sent():
    dt = 1e-3
    comp = _compensator()
    t = 4e-3
    p1 = comp.predict(t, [1.0, 0.5], _at(1, t))
    assert p1.cause is None and p1.periods == 1 and p1.t == t + dt
    assert p1.x == ModelPredictor([0.0, 0.0], dt).predict([1.0, 0.5], [0.0])  # nothing sent
    comp.sent(t, p1, -3.0)                       # expected to act from t + dt
    comp.report(5e-3, 4.0)                       # the plant says: 4 from t = 5 ms on
    p2 = comp.predict(5e-3, [1.0, 0.5], _at(2, 5e-3))
    assert p2.periods == 2 and p2.t == 7e-3
    # period [5, 6) ms: the report (4.0, not the -3.0 this controller expected there);
    # period [6, 7) ms: of the controls sent, the newest due by then (-3.0)
    want = _chain_exact(_chain_exact(np.array([1.0, 0.5]), 4.0, dt), -3.0, dt)
    np.testing.assert_allclose(p2.x, want, rtol=1e-13, atol=1e-15)
    assert comp.reported == 1 and comp.predicted == 2
    comp.reset()
    assert comp.predict(t, [1.0, 0.5], 100.0).cause == "no_estimate"


def test_the_plants_reports_measure_the_delay_of_each_control():
    """Controls of samples 4..9 ms; the plant reports each from two periods later: the
    horizon becomes 2 after ``settle`` reports, whatever the arrival times say (1 here).
    """
    dt = 1e-3
    comp = _compensator(settle=3)
    for k in range(4, 10):
        t = k * dt
        pred = comp.predict(t, [1.0, 0.0], _at(1, t))
        comp.sent(t, pred, float(k))                 # u = k: each control told apart
        if k >= 5:
            comp.report((k - 1 + 2) * dt, float(k - 1))   # the previous one, 2 periods on
            comp.report((k - 1 + 2) * dt, float(k - 1))   # repeated: measured once
    assert comp.measured == 5 and comp.horizon == 2
    assert comp.predict(10 * dt, [1.0, 0.0], _at(1, 10 * dt)).periods == 2
    comp.report(20 * dt, 123.0)                      # not a control it sent: nothing
    assert comp.measured == 5


# -- plans: the controller's controls for the next samples, the plant's hold -------------------

@pytest.mark.parametrize("example,t_s", [("example1_ntv", 3.0), ("example1_ntv", 5.9),
                                         ("example3_smc_tp3", 2.9)])
def test_each_entry_of_a_plan_is_the_law_at_its_sample_on_the_predicted_state(example_path,
                                                                              example, t_s):
    """The plan from the lockstep state at t_s: entry j must be the law at t_{s+j} on the
    state solve_ivp gives after the reported control and entries 1..j-1 (an independent
    integrator, the law called directly).  Measured: relative difference at most 3.1e-15
    (Example 1 at 5.9 s, 0.1 s before tp; 3.2e-16 at 3 s, 5.9e-16 for the sliding mode).
    """
    from pt_core.config import ClosedLoopConfig, build_controller
    from pt_core.simulate import simulate_sampled
    cfg = ClosedLoopConfig.from_file(example_path(example))
    rate = cfg.plant["rate_hz"]
    ref = simulate_sampled(cfg, duration=t_s + 0.01)
    s = int(round(t_s * rate))
    law = build_controller(cfg.controller)
    a = cfg.controller["system.a"]
    planner = ControlPlanner(a, rate, steps=8)
    planner.report(s / rate, ref.u[s])
    plan = planner.plan(s / rate, ref.x[s].tolist(), lambda t, x: law.compute(t, x).u)
    assert len(plan) == 8 and planner.reported == 1 and planner.planned == 1
    controls = [ref.u[s]]
    worst = 0.0
    for j, u in enumerate(plan, start=1):
        x_j = _ivp(a, ref.x[s], controls, 1.0 / rate)
        want = law.compute((s + j) / rate, x_j.tolist()).u
        worst = max(worst, abs(u - want) / max(abs(want), 1e-300))
        controls.append(u)
    assert worst <= 3e-14, worst


def test_a_plan_without_a_report_starts_from_the_newest_plan_sent():
    """No report for the input's sample: its period is predicted with the entry of the newest
    plan for it (the one the plant holds if the loop keeps its delay), else 0.
    """
    dt = 1e-3
    planner = ControlPlanner([0.0, 0.0], 1.0 / dt, steps=3)
    assert planner.first_control(4 * dt) == 0.0                 # nothing sent: the plant's 0
    first = planner.plan(4 * dt, [1.0, 0.5], lambda t, x: 100.0 * t)
    assert first == pytest.approx([0.5, 0.6, 0.7], rel=1e-12)   # the law at 5, 6, 7 ms
    assert planner.first_control(6 * dt) == first[1]
    assert planner.first_control(9 * dt) == first[2]            # after it: its last entry
    planner.report(6 * dt, -2.0)                                # the plant says otherwise
    assert planner.first_control(6 * dt) == -2.0 and planner.reported == 1
    seen = []
    planner.plan(6 * dt, [1.0, 0.5], lambda t, x: seen.append(list(x)) or 0.0)
    want = ModelPredictor([0.0, 0.0], dt).predict([1.0, 0.5], [-2.0])
    np.testing.assert_allclose(seen[0], want, rtol=1e-15)
    planner.reset()
    assert planner.first_control(9 * dt) == 0.0 and planner.planned == 0
    shared = AppliedControls(dt)                                # another reader's reports
    shared.add(6 * dt, 4.5)
    assert ControlPlanner([0.0, 0.0], 1.0 / dt, 3, shared).first_control(6 * dt) == 4.5
    with pytest.raises(ValueError, match="latency.plan_steps"):
        ControlPlanner([0.0], 1000.0, steps=0)


def test_the_plant_holds_the_newest_control_and_plan_by_the_sample_each_came_from():
    dt = 1e-3
    held = HeldControl()
    assert held.at(0.0, dt) == 0.0                                   # nothing yet: 0
    held = held.with_control(5 * dt, 2.0, 1.0)
    assert held.at(6 * dt, dt) == 2.0 and held.at(50 * dt, dt) == 2.0   # a control: held
    assert held.with_control(4 * dt, 9.0, 2.0) is None                # older: kept out
    plan = held.with_plan(5 * dt, [3.0, 4.0, 5.0], 3.0)
    assert plan.received == 3.0 and plan.with_plan(4 * dt, [1.0], 4.0) is None
    # of the same sample the plan gives every sample: entry j from j periods after it on,
    # the last one held after it
    assert [plan.at(k * dt, dt) for k in range(5, 11)] == [3.0, 3.0, 4.0, 5.0, 5.0, 5.0]
    # a control of a later sample: its own next sample, then the older plan where it covers
    newer = plan.with_control(6 * dt, 7.0, 5.0)
    assert [newer.at(k * dt, dt) for k in range(7, 11)] == [7.0, 5.0, 7.0, 7.0]
    # the same sample again replaces (the controller's u = 0 when deactivated)
    stop = newer.with_control(6 * dt, 0.0, 6.0).with_plan(6 * dt, [0.0, 0.0], 6.0)
    assert [stop.at(k * dt, dt) for k in range(7, 12)] == [0.0] * 5
    assert plan.with_plan(6 * dt, [], 7.0) is None                    # an empty plan: none


def test_compensation_auto_plans_on_the_state_only():
    assert compensation_mode("auto", "state") == "plan"
    assert compensation_mode("auto", "state_estimate") == "none"
    for mode in ("plan", "none", "model"):
        assert compensation_mode(mode, "state_estimate") == mode
    assert resolve_params("controller", {})["latency.compensation"] == "auto"
    with pytest.raises(ValueError, match="latency.plan_steps"):
        resolve_params("controller", {"latency.plan_steps": 0})

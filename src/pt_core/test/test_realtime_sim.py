"""The latency compensation against no prediction, with injected delays and jitter.

pt_core.realtime_sim runs the real-time loop of the nodes event by event (the plant's late
ticks and catch-up, every message's delivery, every callback's duration, machine stalls)
with the controller's ControlPlanner or LatencyCompensator, the plant's HeldControl and the
observer's AppliedControls, the classes the nodes run, on the paper's Examples 1 (state
feedback) and 2 (output feedback) at 1 kHz.  The same seed gives the same timing with and
without compensation, so each comparison is paired.  The reference of plans is lockstep
(pt_core.simulate.simulate_sampled): with the exact model every plan's entry for a sample is
the lockstep law there, whatever the delay.  Example 2 starts in real time at 3.5 s, from
the lockstep state there (before T = 4 and tp = 6, where its gains are large), to keep the
test cheap.
"""

from __future__ import annotations

import numpy as np
import pytest

from pt_core.config import ClosedLoopConfig
from pt_core.realtime_sim import RealtimeTiming, simulate_realtime
from pt_core.simulate import simulate_sampled

TP = 6.0
DURATION = 6.05

#: Timing profiles (s): "quiet" (deliveries of 0.1-0.3 ms, the loop within a period);
#: "loaded" (deliveries and callbacks several times longer, 5 % of them 2 ms later still,
#: ten 3 ms machine stalls a second: the loop takes one to several periods, as the
#: three-process loop did here at load 5-8).
PROFILES = {
    "quiet": RealtimeTiming(),
    "loaded": RealtimeTiming(hop=(3e-4, 3e-4), compute=(1e-4, 2e-4), p_slow=0.05, slow=2e-3,
                             stall_rate=10.0, stall_mean=3e-3),
}


@pytest.fixture(scope="module")
def configs(example_path):
    return {ex: ClosedLoopConfig.from_file(example_path(ex))
            for ex in ("example1_ntv", "example2_output_feedback")}


START = {"example1_ntv": 0.0, "example2_output_feedback": 3.5}


def _norm(cfg, timing, example, **kw) -> float:
    return simulate_realtime(cfg, timing, DURATION, start=START[example], **kw).norm_before(TP)


SEEDS = (0, 1)


@pytest.mark.parametrize("profile", sorted(PROFILES))
@pytest.mark.parametrize("example", ["example1_ntv", "example2_output_feedback"])
def test_compensation_is_never_worse_than_none(configs, example, profile):
    """The defaults (``latency.compensation: auto``: plans on the state, none on an
    estimate) against ``latency.compensation: none``, the plant reporting its control in
    both, seed by seed.  Measured over seeds 0-7 (compensated / none,
    benchmarks/bench_compensation.py): Example 1 quiet 8.6e-4 to 1.1e-3, loaded 5.0e-9 to
    8.3e-8 (2.3e-14 on every seed: lockstep's), heavy timing 1.3e-12 to 4.9e-6; Example 2 1
    (auto is none there: see the test of plans on an estimate below).
    """
    cfg = configs[example]
    for seed in SEEDS:
        timing = RealtimeTiming(**{**PROFILES[profile].__dict__, "seed": seed})
        on = _norm(cfg, timing, example)
        off = _norm(cfg, timing, example, compensation="none")
        assert on <= off, f"seed {seed}: {on:.3g} compensated, {off:.3g} without"


@pytest.mark.parametrize("profile", sorted(PROFILES))
def test_plans_give_lockstep_accuracy_whatever_the_delay(configs, profile):
    """Example 1 with the defaults (plans of 20 controls): the plant applies at each sample
    the newest plan's entry for it, the law at that sample on the exactly predicted state,
    so the loop is the lockstep loop (simulate_sampled) also when the delay changes from one
    control to the next and the plant misses periods (loaded: 3 ms stalls).  Measured:
    2.3e-14 quiet and loaded (seeds 0-7), lockstep 2.3e-14; without compensation 2.2e-11
    quiet, 1.1e-6 loaded; ``latency.compensation: model`` 4.1e-10 loaded (median).
    """
    cfg = configs["example1_ntv"]
    ref = simulate_sampled(cfg, duration=DURATION)
    lockstep = float(np.linalg.norm(ref.x[np.searchsorted(ref.t, TP) - 1]))
    for seed in SEEDS:
        timing = RealtimeTiming(**{**PROFILES[profile].__dict__, "seed": seed})
        got = _norm(cfg, timing, "example1_ntv")
        assert got <= 10.0 * lockstep, f"seed {seed}: {got:.3g}, lockstep {lockstep:.3g}"
        assert _norm(cfg, timing, "example1_ntv", compensation="none") > 100.0 * got


def test_plans_on_an_estimate_are_worse_than_none_which_is_why_auto_does_not_plan(configs):
    """Example 2 with ``latency.compensation: plan`` against none, loaded timing: the
    observer revises its estimate at every sample, the plant's entries come from plans of
    estimates of different ages as the delay changes, and the high gains near tp carry the
    revisions into u; the periods a late tick caught up held plan entries the observer does
    not know (its reports carry the published samples' only).  Measured: 13x to 1600x worse
    than none over seeds 0-7 (median 590x); with a constant delay plans equal lockstep
    (2.6e-7).  ``auto`` therefore plans only on the state.
    """
    ex = "example2_output_feedback"
    cfg = configs[ex]
    timing = RealtimeTiming(**{**PROFILES["loaded"].__dict__, "seed": 0})
    assert _norm(cfg, timing, ex, compensation="plan") > 5.0 * _norm(cfg, timing, ex)


def test_output_feedback_needs_the_control_the_plant_applied(configs):
    """Example 2 without the plant's report: the observer takes the control stamped a period
    before each interval, which the loop (two hops and back) often missed: measured 4.3e-4
    against 3.0e-7 with the report, both without compensation (quiet timing, seed 0; from
    t = 0 in real time: 4.9e-4 against 3.0e-7).
    """
    ex = "example2_output_feedback"
    cfg = configs[ex]
    with_report = _norm(cfg, PROFILES["quiet"], ex, compensation="none")
    by_stamp = _norm(cfg, PROFILES["quiet"], ex, compensation="none", report=False)
    assert with_report < 1e-2 * by_stamp


def test_a_stall_near_tp_costs_the_prescribed_time_unless_a_plan_covers_it(example_path):
    """Example 1 at 250 Hz with tp = 2.5 s, the run of tests/test_realtime_accuracy.py.
    Machine stalls (2-30 ms, 1 to 29 of them) that all end before tp - 0.25 s leave ||x|| at
    tp as without them, with or without plans; one 10 ms stall 60 ms before tp costs the
    prescribed time without plans, and nothing with them: the plant integrates the periods
    it missed with the plan's entry of each.  Measured: 1.70e-9 without stalls, the 12 sets
    of early stalls 1.0000001x that; the late stall: plans 1.70e-9, none 9.3e-4,
    ``model`` 3.2e-4; a 70 ms stall 30 ms before tp (17 periods, the plan 20): plans 1.70e-9,
    none 0.20, model 25; one of 80 ms (longer than the plan) 1.6e-3.
    """
    cfg = ClosedLoopConfig.from_file(example_path("example1_ntv"))
    cfg.plant["rate_hz"] = cfg.controller["rate_hz"] = 250.0
    cfg.controller["tp"] = 2.5

    def norm(stalls, **kw) -> float:
        timing = RealtimeTiming(stalls=tuple(stalls))
        return simulate_realtime(cfg, timing, 2.6, **kw).norm_before(2.5)

    base = norm([])
    assert base < 2e-9
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(12):
        starts = np.sort(rng.uniform(0.05, 2.22, rng.integers(1, 30)))
        stalls = [(s, min(s + rng.uniform(0.002, 0.03), 2.25)) for s in starts]
        worst = max(worst, norm(stalls))
    assert worst <= 2.0 * base, f"{worst:.3g} with stalls before tp - 0.25 s, {base:.3g} without"
    for late in ([(2.441, 2.451)], [(2.40, 2.47)]):
        assert norm(late) <= 2.0 * base, late
        assert norm(late, compensation="none") > 2e4 * base
        assert norm(late, compensation="model") > 2e4 * base
    assert norm([(2.38, 2.46)]) > 1e4 * base       # longer than the plan: not covered
    with pytest.raises(ValueError, match="stalls"):
        norm([(1.0, 0.5)])

"""The latency compensation against no prediction, with injected delays and jitter.

pt_core.realtime_sim runs the real-time loop of the nodes event by event (the plant's late
ticks and catch-up, every message's delivery, every callback's duration, machine stalls)
with the controller's LatencyCompensator and the observer's AppliedControls, the classes the
nodes run, on the paper's Examples 1 (state feedback) and 2 (output feedback) at 1 kHz.  The
same seed gives the same timing with and without compensation, so each comparison is
paired.  Where the loop keeps its deadline the reference is lockstep
(pt_core.simulate.simulate_sampled): an exact prediction of a one-period delay evaluates the
law where lockstep does.  Example 2 starts in real time at 3.5 s, from the lockstep state
there (before T = 4 and tp = 6, where its gains are large), to keep the test cheap.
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
    """The defaults (``latency.compensation: model``, ``latency.settle``) against
    ``latency.compensation: none``, the plant reporting its control in both, seed by seed.
    Measured over seeds 0-7 (compensated / none, benchmarks/bench_compensation.py): Example 1
    quiet 8.3e-4 to 4.7e-3, loaded 2.9e-5 to 0.04; Example 2 quiet 0.67 to 0.92, loaded 1 (the
    delay never stayed the same for latency.settle controls: no prediction, as without it).
    With latency.settle 1 (the horizon following every measured delay) Example 1 loaded was
    worse than none on 2 of 8 seeds and Example 2 on 6 of 8 (docs/realtime.md).
    """
    cfg = configs[example]
    for seed in SEEDS:
        timing = RealtimeTiming(**{**PROFILES[profile].__dict__, "seed": seed})
        on = _norm(cfg, timing, example)
        off = _norm(cfg, timing, example, compensation="none")
        assert on <= off, f"seed {seed}: {on:.3g} compensated, {off:.3g} without"


def test_compensation_recovers_lockstep_accuracy_when_the_loop_keeps_its_deadline(configs):
    """Quiet timing, Example 1: every control acts one period after its sample, which the
    prediction makes exact; lockstep (simulate_sampled) is the reference.  Measured:
    2.3e-14 real time, 2.3e-14 lockstep; without compensation 8.6e-11.
    """
    cfg = configs["example1_ntv"]
    ref = simulate_sampled(cfg, duration=DURATION)
    lockstep = float(np.linalg.norm(ref.x[np.searchsorted(ref.t, TP) - 1]))
    got = _norm(cfg, PROFILES["quiet"], "example1_ntv")
    assert got <= 10.0 * lockstep
    assert _norm(cfg, PROFILES["quiet"], "example1_ntv", compensation="none") > 100.0 * got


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


def test_a_stall_costs_the_prescribed_time_only_close_to_tp(example_path):
    """Example 1 at 250 Hz with tp = 2.5 s, the run of tests/test_realtime_accuracy.py, whose
    bound is judged when the loop kept its schedule over the last 0.25 s before tp: machine
    stalls (2-30 ms, 1 to 29 of them) that all end before tp - 0.25 s leave ||x|| at tp as
    without them, one 10 ms stall 60 ms before tp does not.  Measured (compensated, quiet
    timing otherwise): 1.70e-9 without stalls, the 12 sets of stalls at most 1.26x that;
    the late stall 3.2e-4 (1.9e5x), without compensation 9.3e-4.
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
    late = [(2.441, 2.451)]
    assert norm(late) > 2e4 * base
    assert norm(late, compensation="none") > 2e4 * base
    with pytest.raises(ValueError, match="stalls"):
        norm([(1.0, 0.5)])

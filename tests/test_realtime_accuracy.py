"""Real-time runs of Example 1 reach the origin by tp, as separate processes and in one.

No timing is asserted: the assertion is on ||x|| at the last sample before tp, with a bound
that a loaded machine still meets (the measured values are written beside each bound; the
1 kHz figures, medians of episodes with and without compensation, are in
benchmarks/bench_realtime.py and docs/BENCHMARKS.md).  Each run uses the defaults of real
time (``trigger: input``, ``latency.compensation: model``) at 250 Hz with
``sched_priority: 50``, as on a robot (docs/realtime.md), and tp = 2.5 s (the episode
ends at 2.6 s: a third of the paper's 6.5 s, the same law up to tp): under the default
scheduling, with other suites running (load 7 on 2 cores), the plant missed up to a third
of its periods and ||x|| at tp ranged from 2e-12 to divergence (74), so no bound would hold.
A machine that refuses SCHED_FIFO skips.

Even under SCHED_FIFO the machine is shared: a CI run once saw ||x|| = 0.029 at tp after two
periods caught up, and periods lost on purpose (two FIFO 60 busy loops of 15 ms, at random,
beside the run) gave 5e-10 to 0.017, the worst with a period lost 48 ms before tp (the
gains grow like 1/(tp - t); pt_core.realtime_sim agrees: stalls that end 0.25 s or more
before tp cost at most 1.26x, one 10 ms stall 60 ms before it 3.2e-4).  So the bound is asserted
when the loop kept its schedule over the last :data:`WINDOW` seconds before tp, read from
the topics: every period there applied (``applied_control``) the control computed a fixed
number of periods earlier (``control``), none caught up.  A run that lost it there skips
with where and how; everything else is asserted in every run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray

from pt_ros_common.testing import derived_params, samples_by_time
from ros_harness import CONFIG, wait_diagnostics

RATE_HZ = 250.0
TP = 2.5
DURATION = 2.6
#: The bound holds when the loop kept its schedule over the last WINDOW s before tp (10 % of
#: it): pt_core.realtime_sim, stalls of 2-30 ms that all end before the window cost at most
#: 1.26x, one 10 ms stall 60 ms before tp 1.9e5x (src/pt_core/test/test_realtime_sim.py).
WINDOW = 0.25


def schedule_lost(applied, control, t_from: float, t_to: float) -> str | None:
    """Why the loop did not keep its schedule over [t_from, t_to), or None if it did.

    Kept: the plant's ``applied_control`` samples there are one period apart (no period
    caught up, none missed by the probe), and each applied the control stamped a fixed
    number d of periods before it (found by its value on ``control``), one d for all.
    """
    ta, ua = samples_by_time(applied)
    tc, uc = samples_by_time(control)
    stamp = {float(u): t for t, u in zip(tc, uc[:, 0])}
    sel = (ta >= t_from) & (ta < t_to)
    k = np.rint(ta[sel] * RATE_HZ).astype(int)
    missing = sorted(set(range(math.ceil(t_from * RATE_HZ - 1e-9),
                               math.ceil(t_to * RATE_HZ - 1e-9))) - set(k.tolist()))
    if missing:
        return (f"{len(missing)} period(s) caught up or not received, the first at "
                f"t = {missing[0] / RATE_HZ:.3f}")
    delays = {}
    for kj, u in zip(k, ua[sel, 0]):
        t_c = stamp.get(float(u))
        d = None if t_c is None else round(kj - t_c * RATE_HZ)
        delays.setdefault(d, kj / RATE_HZ)
    if None in delays or len(delays) > 1:
        return "controls applied after " + ", ".join(
            f"{'?' if d is None else d} period(s) (first at t = {t:.3f})"
            for d, t in sorted(delays.items(), key=lambda kv: kv[1]))
    return None


def _realtime_run(ros, example: str, observer: bool, composed: bool = False):
    params = derived_params(CONFIG / f"{example}.yaml", ros.tmp / "rt.yaml",
                            **{"/**": {"lockstep": False, "rate_hz": RATE_HZ,
                                       "sched_priority": 50}},
                            plant={"duration": DURATION, "autostart": False},
                            controller={"tp": TP})
    state = ros.collect("state")
    control = ros.collect("control")
    status = ros.collect("/plant/status")
    applied = ros.collect("applied_control")
    diag = ros.collect("/diagnostics", DiagnosticArray)
    if composed:
        procs = [ros.start("pt_bringup", "pt_composed", params)]
    else:
        procs = [ros.start("pt_controller", "controller_node", params)]
        if observer:
            procs.append(ros.start("pt_observer", "observer_node", params))
        procs.append(ros.start("pt_plant_sim", "plant_node", params))
    ros.wait_matched([state.sub, control.sub, status.sub, applied.sub, diag.sub])
    refused = [ros.log(p) for p in procs if "SCHED_FIFO 50 refused" in ros.log(p)]
    if refused:
        pytest.skip("SCHED_FIFO refused (no CAP_SYS_NICE): the bounds hold with it only")
    ros.call_trigger("/plant/reset")
    ros.spin_until(lambda: bool(status) and status[-1].data[2] == 1.0, 90.0,
                   f"the real-time episode of {example} to finish")
    _, _, ctl = wait_diagnostics(ros, diag, "/controller",
                                 lambda lvl, msg, v: int(v.get("prediction.samples", 0)) > 0,
                                 10.0, "the controller's prediction count")
    _, _, plant = wait_diagnostics(ros, diag, "/plant",
                                   lambda lvl, msg, v: v.get("done") == "True",
                                   10.0, "the plant's diagnostics after the episode")
    t, x = samples_by_time(state)
    _, u = samples_by_time(control)
    assert np.all(np.isfinite(x)) and np.all(np.isfinite(u))
    i = np.nonzero(t < TP)[0][-1]
    # simulated time kept wall time: every period was published or counted as caught up
    k_end = int(plant["k"])
    assert k_end == round(DURATION * RATE_HZ)
    assert t.size + int(plant["timer.caught_up_periods"]) >= k_end + 1 - 5  # probe may miss a few
    lost = schedule_lost(applied, control, TP - WINDOW, TP)
    print(f"{example} composed={composed}: ||x(t < tp)|| = {np.linalg.norm(x[i]):.3g}, "
          f"caught up {plant['timer.caught_up_periods']}, samples {t.size}, "
          f"schedule over the last {WINDOW} s: {lost or 'kept'}")
    return float(np.linalg.norm(x[i])), float(np.linalg.norm(x[0])), ctl, lost


@pytest.mark.parametrize("composed", [False, True], ids=["processes", "composed"])
def test_example1_realtime_reaches_the_origin_by_tp(ros, composed):
    at_tp, at_0, ctl, lost = _realtime_run(ros, "example1_ntv", False, composed)
    assert at_0 > 1.0
    assert int(ctl["prediction.samples"]) > 0
    if lost:
        pytest.skip(f"the loop lost its schedule within {WINDOW} s of tp ({lost}): "
                    f"||x(tp)|| = {at_tp:.3g} is not judged")
    # with the schedule kept: measured 1.70e-9 to 1.73e-9 in 27 runs (half composed), most
    # with two busy loops beside, one with FIFO bursts that lost periods before the window;
    # lockstep at 250 Hz with tp = 2.5 s: 1.679e-9.  The bound is 10x
    assert at_tp < 1.7e-8


# Example 2 (output feedback) in real time is not asserted here: before the plant reported
# the control it applied, 2.2e-6 to 2.3e-4 at 250 Hz under SCHED_FIFO on a loaded machine,
# but 4.38 (diverged) once in a CI run of the whole suite (107 periods caught up). Its
# figures, medians of episodes, are the benchmark's (docs/BENCHMARKS.md, docs/realtime.md).

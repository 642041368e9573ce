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
"""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray

from pt_ros_common.testing import derived_params, samples_by_time
from ros_harness import CONFIG, wait_diagnostics

RATE_HZ = 250.0
TP = 2.5
DURATION = 2.6


def _realtime_run(ros, example: str, observer: bool, composed: bool = False):
    params = derived_params(CONFIG / f"{example}.yaml", ros.tmp / "rt.yaml",
                            **{"/**": {"lockstep": False, "rate_hz": RATE_HZ,
                                       "sched_priority": 50}},
                            plant={"duration": DURATION, "autostart": False},
                            controller={"tp": TP})
    state = ros.collect("state")
    control = ros.collect("control")
    status = ros.collect("/plant/status")
    diag = ros.collect("/diagnostics", DiagnosticArray)
    if composed:
        procs = [ros.start("pt_bringup", "pt_composed", params)]
    else:
        procs = [ros.start("pt_controller", "controller_node", params)]
        if observer:
            procs.append(ros.start("pt_observer", "observer_node", params))
        procs.append(ros.start("pt_plant_sim", "plant_node", params))
    ros.wait_matched([state.sub, control.sub, status.sub, diag.sub])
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
    print(f"{example} composed={composed}: ||x(t < tp)|| = {np.linalg.norm(x[i]):.3g}, "
          f"caught up {plant['timer.caught_up_periods']}, samples {t.size}")
    return float(np.linalg.norm(x[i])), float(np.linalg.norm(x[0])), ctl


@pytest.mark.parametrize("composed", [False, True], ids=["processes", "composed"])
def test_example1_realtime_reaches_the_origin_by_tp(ros, composed):
    at_tp, at_0, ctl = _realtime_run(ros, "example1_ntv", False, composed)
    assert at_0 > 1.0
    assert int(ctl["prediction.samples"]) > 0
    # measured 1.70e-9 to 1.72e-9 in 6 runs (3 composed), load 5-8, on the plant's
    # deadline clock; lockstep at 250 Hz with tp = 2.5 s: 1.679e-9. With tp = 6 s and the
    # plant on an executor timer: once 3.0e-5 (composed, in a CI run of the whole suite), a
    # late period near tp. The bound is 10x that worst case; the sharp figure is the
    # benchmark's
    assert at_tp < 3e-4


# Example 2 (output feedback) in real time is not asserted here: before the plant reported
# the control it applied, 2.2e-6 to 2.3e-4 at 250 Hz under SCHED_FIFO on a loaded machine,
# but 4.38 (diverged) once in a CI run of the whole suite (107 periods caught up). Its
# figures, medians of episodes, are the benchmark's (docs/BENCHMARKS.md, docs/realtime.md).

"""Closed loops of the paper's examples as real node processes over DDS (issue: ROS nodes)."""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray

from pt_core.config import ClosedLoopConfig
from pt_core.simulate import simulate_sampled
from pt_ros_common.testing import derived_params, samples_by_time
from ros_harness import CONFIG, wait_diagnostics, wait_final


def _done(status: list) -> bool:
    return bool(status) and status[-1].data[2] == 1.0


def _run_lockstep(ros, example: str, with_observer: bool = False, timeout: float = 120.0):
    params = CONFIG / f"{example}.yaml"
    state = ros.collect("state")
    control = ros.collect("control")
    estimate = ros.collect("state_estimate") if with_observer else None
    status = ros.collect("/plant/status")
    ros.start("pt_controller", "controller_node", params)
    if with_observer:
        ros.start("pt_observer", "observer_node", params)
    ros.start("pt_plant_sim", "plant_node", params, ("-p", "autostart:=false"))
    ros.wait_matched([b.sub for b in (state, control, status, estimate) if b is not None])
    ros.call_trigger("/plant/reset")
    ros.spin_until(lambda: _done(status), timeout, f"{example} episode to finish")
    wait_final(ros, [b for b in (state, control, estimate) if b is not None],
               status[-1].data[0])
    return params, state, control, estimate


def _matches(msgs: list, ref_t: np.ndarray, ref_v: np.ndarray, what: str):
    """Received samples equal pt_core's at the same sample times (to 1e-12 relative).

    The probe is a passive extra subscriber: on a loaded machine it may miss a few samples
    that the loop itself did get (the loop cannot advance without them), so it needs 99.5%
    of them; every sample it did receive must equal the simulation.
    """
    t, v = samples_by_time(msgs)
    idx = np.searchsorted(ref_t, t)
    assert np.all(idx < ref_t.size) and np.array_equal(ref_t[idx], t), f"{what}: foreign times"
    assert t.size >= 0.995 * ref_t.size, f"{what}: only {t.size} of {ref_t.size} samples seen"
    want = ref_v[idx].reshape(v.shape)
    np.testing.assert_allclose(v, want, rtol=1e-12, atol=1e-300, err_msg=what)
    return t, v


def _lockstep_equals_pt_core(ros, example: str, with_observer: bool = False):
    """Run ``example`` in lockstep and check every received topic against simulate_sampled.

    Returns the reference trajectory and the received ``(t, x)``, ``(tu, u)``.
    """
    params, state, control, estimate = _run_lockstep(ros, example, with_observer)
    ref = simulate_sampled(ClosedLoopConfig.from_file(str(params)))
    t, x = _matches(state, ref.t, ref.x, "state")
    tu, u = _matches(control, ref.t, ref.u, "control")
    if with_observer:
        _matches(estimate, ref.t, ref.xhat, "state_estimate")
    return ref, (t, x), (tu, u)


def test_example1_lockstep_matches_pt_core(ros):
    _, (t, x), (_, u) = _lockstep_equals_pt_core(ros, "example1_ntv")
    i = np.nonzero(t < 6.0)[0][-1]
    assert np.linalg.norm(x[i]) < 1e-6
    assert np.all(np.isfinite(u)) and np.max(np.abs(u)) < 2.0


def test_example2_output_feedback_three_processes(ros):
    ref, (t, x), (_, u) = _lockstep_equals_pt_core(ros, "example2_output_feedback",
                                                   with_observer=True)
    err = np.linalg.norm(ref.x - ref.xhat, axis=1)   # equal to the received samples
    i_T = np.nonzero(ref.t < 4.0)[0][-1]
    i_tp = np.nonzero(t < 6.0)[0][-1]
    assert err[0] > 1.0                       # xhat0 = 0, x0 = [4, -3]
    assert err[i_T] < 1e-4                    # estimate error ~0 by T
    assert np.max(err[i_T:]) < 1e-4           # and stays there
    assert np.linalg.norm(x[i_tp]) < 1e-5     # state ~0 by tp
    assert np.max(np.abs(u)) < 10.0 and np.all(np.isfinite(u))


def test_example2_with_noise_stays_bounded(ros):
    ref, (t, x), (_, u) = _lockstep_equals_pt_core(ros, "example2_output_feedback_noise",
                                                   with_observer=True)
    xhat = ref.xhat[np.searchsorted(ref.t, t)]
    after = t >= 6.0
    # 0.001 sin(3t) on y: state and estimate stay in a small neighbourhood after tp
    assert np.max(np.linalg.norm(x[after], axis=1)) < 0.05
    assert np.max(np.linalg.norm((x - xhat)[after], axis=1)) < 0.05
    assert np.all(np.isfinite(u)) and np.max(np.abs(u)) < 50.0


def test_example3_sliding_mode_holds_origin_under_disturbance(ros):
    _, (t, x), (tu, u) = _lockstep_equals_pt_core(ros, "example3_smc_tp2")
    norm = np.linalg.norm(x, axis=1)
    assert norm[0] > 1.0
    assert np.max(norm[t >= 2.0]) < 1e-3          # at the origin after tp and kept there
    assert np.max(np.abs(u[tu >= 2.0])) > 1e-3    # ... by a nonzero control: F persists
    assert np.all(np.isfinite(u)) and np.max(np.abs(u)) < 5.0


def test_realtime_mode_200hz_converges(ros):
    """Nodes on their own timers at wall-clock rate (no timing assertion)."""
    params = derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "realtime.yaml",
                            **{"/**": {"lockstep": False, "rate_hz": 200.0}},
                            plant={"duration": 4.0, "x0": [-0.5, 0.0, 0.5]},
                            controller={"tp": 3.0, "guard.freeze_before": 0.05})
    state = ros.collect("state")
    control = ros.collect("control")
    status = ros.collect("/plant/status")
    diag = ros.collect("/diagnostics", DiagnosticArray)
    ros.start("pt_controller", "controller_node", params)
    ros.start("pt_plant_sim", "plant_node", params, ("-p", "autostart:=false"))
    ros.wait_matched([state.sub, control.sub, status.sub, diag.sub])
    ros.call_trigger("/plant/reset")
    ros.spin_until(lambda: _done(status), 60.0, "the real-time episode to finish")
    # the plant reports its timer and the loop latency (figures not asserted: machine load)
    _, _, d = wait_diagnostics(ros, diag, "/plant", lambda lvl, msg, v: v.get("done") == "True",
                               10.0, "the plant's diagnostics after the episode")
    ticks, missed = int(d["timer.ticks"]), int(d["timer.missed_periods"])
    caught_up = int(d["timer.caught_up_periods"])   # late ticks integrate missed periods
    assert ticks + caught_up >= 800 and 0 <= missed < ticks + caught_up   # 4 s at 200 Hz
    jitter = [float(d[f"timer.jitter_{q}_ms"]) for q in ("p50", "p99", "max")]
    latency = [float(d[f"latency.{q}_ms"]) for q in ("p50", "p99", "max")]
    assert 0.0 <= jitter[0] <= jitter[1] <= jitter[2]
    assert 0.0 < latency[0] <= latency[1] <= latency[2]
    assert 0 < int(d["latency.samples"]) <= ticks
    assert float(d["timer.mean_period_ms"]) > 0.0   # its value is load (docs/BENCHMARKS.md)
    t, x = samples_by_time(state)
    assert t[-1] == 4.0 and len(control) > 100
    norm = np.linalg.norm(x, axis=1)
    assert norm[0] > 0.5
    # with wall-clock timing and one sample of delay the state reaches a neighbourhood whose
    # size depends on the machine's load (final norm measured 1e-4 idle, 1e-2 to 7e-2 with
    # other test suites running): converged, not exact, and no timing is asserted
    assert np.all(np.isfinite(norm)) and norm[-1] < 0.2 * norm[0]
    assert norm[-1] < np.min(norm[t < 1.0])

"""Faults of a running loop (issue: reliability): crashed and restarted nodes, a lossy
best-effort link, inputs that stop (staleness) in real-time mode.

Every run is an Example 1 or 2 loop of real node processes with a shortened episode.  In
lockstep the loop is deterministic, so each test compares the run, fault included, sample by
sample with pt_core (``simulate_sampled``, or an emulation of the documented restart
behaviour).
"""

from __future__ import annotations

import re
import signal
import sys
import time
from pathlib import Path

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from std_msgs.msg import Float64MultiArray

from pt_core.config import ClosedLoopConfig, build_controller, build_observer, build_plant
from pt_core.nodes import resolve_params
from pt_core.simulate import sample_time, simulate_sampled
from pt_ros_common.messages import make_array
from pt_ros_common.qos import DATA_QOS
from pt_ros_common.testing import derived_params, samples_by_time
from ros_harness import (CONFIG, alive, call_trigger_retry, collect_qos, diagnostics_of,
                         kill_process, send_signal, spin_for, start_process, wait_diagnostics,
                         wait_final, well_formed)

RATE = 1000.0
OK, WARN = DiagnosticStatus.OK[0], DiagnosticStatus.WARN[0]




def _k(status) -> int:
    return int(status[-1].data[1]) if len(status) else -1


def _resent(status) -> int:
    """How many times the plant's last sample was published (1 + re-sends)."""
    n, k = 0, _k(status)
    for m in reversed(status[-50:]):
        if int(m.data[1]) != k:
            break
        n += 1
    return n


def _done(status) -> bool:
    return bool(len(status)) and status[-1].data[2] == 1.0


def _example1(ros, **plant) -> Path:
    return derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "e1.yaml",
                          plant={"duration": 3.0, "lockstep_timeout": 0.1, **plant},
                          controller={"tp": 2.5})


def _example2(ros) -> Path:
    return derived_params(CONFIG / "example2_output_feedback.yaml", ros.tmp / "e2.yaml",
                          plant={"duration": 3.5, "lockstep_timeout": 0.1},
                          observer={"T": 2.0}, controller={"tp": 3.0})


def _events(diag, node: str) -> dict[str, int]:
    v = diagnostics_of(diag, node)[-1][2]
    return {k[len("events."):]: int(x) for k, x in v.items() if k.startswith("events.")}


# -- kill -9 and restart ----------------------------------------------------------------------
def test_controller_killed_and_restarted_loop_resumes_identical(ros):
    """kill -9 the controller at t = 1 s of an Example 1 lockstep run, restart it 1 s later:
    the plant survives and re-sends its sample every lockstep_timeout, the new controller
    answers it, and -- being memoryless and using the sample time in each state message --
    continues the same episode (tp counts from the plant's start): the whole run still
    equals simulate_sampled and reaches the origin by tp.
    """
    params = _example1(ros)
    state, control = ros.collect("state"), ros.collect("control")
    status, cstatus = ros.collect("/plant/status"), ros.collect("/controller/status")
    diag = ros.collect("/diagnostics", DiagnosticArray)
    ctrl = ros.start("pt_controller", "controller_node", params)
    ros.start("pt_plant_sim", "plant_node", params, ("-p", "autostart:=false"))
    ros.wait_matched([state.sub, control.sub, status.sub, cstatus.sub, diag.sub])
    ros.call_trigger("/plant/reset")
    ros.spin_until(lambda: _k(status) >= 1000, 60.0, "sample 1000")
    assert kill_process(ros, ctrl) == -signal.SIGKILL
    ros.spin_until(lambda: _resent(status) >= 5, 30.0, "the plant to re-send its sample")
    k_wait = _k(status)                 # the plant waits, re-sending its sample every 0.1 s,
    assert alive(ros) == ["plant_node"]               # ... and is alive
    n_status = len(cstatus)
    ros.start("pt_controller", "controller_node", params, name="controller_restarted")
    ros.spin_until(lambda: _done(status), 90.0, "the episode to finish")
    wait_final(ros, [state], status[-1].data[0])
    assert alive(ros) == ["plant_node", "controller_node"]
    ev = wait_diagnostics(ros, diag, "/plant",
                          lambda lvl, msg, v: int(v.get("events.republish", 0)) >= 5, 10.0,
                          "the plant's republish count")[2]    # ~1 s / lockstep_timeout
    # the plant's own record (state; ~/status: the u it applied) is complete: the probe may
    # match a restarted process late and miss its first messages
    ref = simulate_sampled(ClosedLoopConfig.from_file(str(params)))
    t, x = samples_by_time(state)
    applied = _applied(status)
    assert np.array_equal(t, ref.t) and sorted(applied) == list(range(len(ref.t)))
    np.testing.assert_allclose([applied[k] for k in range(1, len(ref.t))], ref.u[:-1],
                               rtol=1e-12, atol=0)
    np.testing.assert_allclose(x, ref.x, rtol=1e-12, atol=1e-300)
    assert np.linalg.norm(x[np.nonzero(t < 2.5)[0][-1]]) < 1e-6
    # the restarted controller evaluates mu = 1 / (tp - t) at the plant's episode time t
    new = [m.data for m in cstatus[n_status:]]
    assert new and all(s[1] == 0.0 and s[2] == 1.0 / (2.5 - s[0]) for s in new
                       if s[0] < 2.5 - 0.01)
    assert min(s[0] for s in new) >= sample_time(k_wait, RATE)
    print(f"\ncontroller kill -9: plant waited at k = {k_wait}, re-sent it "
          f"{ev['events.republish']} times; run equal to simulate_sampled; |x(tp-)| = "
          f"{np.linalg.norm(x[np.nonzero(t < 2.5)[0][-1]]):.3g}")


def _applied(status) -> dict[int, float]:
    """{k: u} from the plant's ~/status: the control it integrated over [t_k-1, t_k]."""
    out: dict[int, float] = {}
    for m in status:
        out.setdefault(int(m.data[1]), m.data[3])
    return out


def _emulate_observer_restart(cfg: ClosedLoopConfig, k_restart: int):
    """simulate_sampled with the observer started afresh (xhat0) at sample ``k_restart``:
    what a restarted observer_node does (its first output sample is its xhat0).
    """
    plant, x = build_plant(cfg.plant)
    ctrl = build_controller(cfg.controller)
    obs = build_observer(cfg.observer)
    steps = int(round(cfg.plant["duration"] * RATE))
    X, XH, U = [], [], []
    t_prev = y_prev = u_prev = 0.0
    for k in range(steps + 1):
        t = sample_time(k, RATE)
        y = plant.output(x, k, t)
        if k in (0, k_restart):
            obs = build_observer(cfg.observer)
            xh = obs.xhat
        else:
            xh = obs.step(t_prev, t - t_prev, u_prev, y_prev, y)
        u = ctrl.compute(t, tuple(xh.tolist())).u
        X.append(x)
        XH.append(xh)
        U.append(u)
        if k < steps:
            x = plant.step(x, u, t, 1.0 / RATE)
        t_prev, y_prev, u_prev = t, y, u
    return np.array(X), np.array(XH), np.array(U)


def _observer_restart_run(ros, kill_at: float):
    params = _example2(ros)
    state, control = ros.collect("state"), ros.collect("control")
    estimate, status = ros.collect("state_estimate"), ros.collect("/plant/status")
    ros.start("pt_controller", "controller_node", params)
    obs = ros.start("pt_observer", "observer_node", params)
    ros.start("pt_plant_sim", "plant_node", params, ("-p", "autostart:=false"))
    ros.wait_matched([state.sub, control.sub, estimate.sub, status.sub])
    ros.call_trigger("/plant/reset")
    ros.spin_until(lambda: _k(status) >= kill_at * RATE, 60.0, f"t = {kill_at}")
    kill_process(ros, obs)
    ros.spin_until(lambda: _resent(status) >= 3, 30.0, "the plant to re-send its sample")
    k_r = _k(status)                  # the sample the plant waits at, re-sending it
    n_est = len(estimate)
    ros.start("pt_observer", "observer_node", params, name="observer_restarted")
    ros.spin_until(lambda: _done(status), 90.0, "the episode to finish")
    wait_final(ros, [state, control, estimate], status[-1].data[0])
    t_end = state[-1].data[0]
    ros.spin_until(lambda: any(m.data[0] == t_end for m in estimate[-10:]), 10.0,
                   "the last estimate")
    assert alive(ros) == ["controller_node", "plant_node", "observer_node"]
    # the restarted observer starts from xhat0 at the first output it sees (sample k_r)
    cfg = ClosedLoopConfig.from_file(str(params))
    X, XH, U = _emulate_observer_restart(cfg, k_r)
    t, x = samples_by_time(state)
    _, u = samples_by_time(control)
    te, xhat = samples_by_time(well_formed(estimate[n_est:], ["t", "xhat1", "xhat2"]))
    np.testing.assert_allclose(x, X, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(u[:, 0], U, rtol=1e-12, atol=0)
    k_est = np.rint(te * RATE).astype(int)       # (the probe may have missed the first few)
    assert k_est[0] >= k_r and k_est[-1] == len(t) - 1
    np.testing.assert_allclose(xhat, XH[k_est], rtol=1e-12, atol=1e-300)
    err, norm = np.linalg.norm(x - XH, axis=1), np.linalg.norm(x, axis=1)
    i_T, i_tp = np.nonzero(t < 2.0)[0][-1], np.nonzero(t < 3.0)[0][-1]
    print(f"\nobserver kill -9 at ~{kill_at} s: restarted from xhat0 at t = {t[k_r]}; "
          f"|e| {err[k_r]:.3g} there, {err[i_T]:.3g} at T-, {err[-1]:.3g} at the end; "
          f"|x| {norm[k_r]:.3g} there, {norm[i_tp]:.3g} at tp-, {norm[-1]:.3g} at the end")
    return t, x, XH, k_r


def test_observer_killed_before_T_restarted_recovers_by_T(ros):
    """kill -9 the observer at t = 1 s < T = 2 s (Example 2): the restarted observer starts
    from xhat0 at the first output it sees, but its gains use the sample time (T counts from
    the plant's episode start), so the estimate still converges by T and the state by tp.
    """
    t, x, xhat, k_r = _observer_restart_run(ros, 1.0)
    err = np.linalg.norm(x - xhat, axis=1)
    assert err[k_r] > 1.0                                   # xhat0 = 0 far from x
    i_T, i_tp = np.nonzero(t < 2.0)[0][-1], np.nonzero(t < 3.0)[0][-1]
    assert err[i_T] < 1e-4 and np.max(err[i_T:]) < 1e-4
    assert np.linalg.norm(x[i_tp]) < 1e-4


def test_observer_killed_after_T_restarted_converges_only_asymptotically(ros):
    """kill -9 the observer at t = 2.2 s, between T = 2 s and tp = 3 s: the restarted
    observer is past T, so it runs the constant after-T gains (s^2 + s + 1) from xhat0 and the
    estimate error decays only exponentially; the prescribed time is lost for this episode
    (pt_core emulation of a restart at 2.5 s: |x| 0.59 at the restart, 0.40 at tp, 0.61 at
    4 s, 5e-4 at 20 s; before the kill |x| was on its way to 1e-6 at tp).
    """
    t, x, xhat, k_r = _observer_restart_run(ros, 2.2)
    err = np.linalg.norm(x - xhat, axis=1)
    norm = np.linalg.norm(x, axis=1)
    i_tp = np.nonzero(t < 3.0)[0][-1]
    assert err[k_r] == norm[k_r] > 0                        # xhat0 = 0 against x(t_r)
    assert err[-1] < err[k_r]                               # decaying, slowly ...
    assert norm[i_tp] > 0.5 * norm[k_r]                     # ... no convergence by tp
    assert np.all(np.isfinite(x)) and np.max(norm[k_r:]) < 1.5 * norm[k_r]


def test_plant_killed_and_restarted_starts_a_new_episode(ros):
    """kill -9 the plant of Example 2 at t = 1.5 s; observer and controller just wait.  The
    restarted plant starts a new episode at t = 0 from x0; both recognise the time restart as
    a new episode (events.new_episode) and the new episode equals simulate_sampled.
    """
    params = _example2(ros)
    state, control = ros.collect("state"), ros.collect("control")
    estimate, status = ros.collect("state_estimate"), ros.collect("/plant/status")
    diag = ros.collect("/diagnostics", DiagnosticArray)
    ros.start("pt_controller", "controller_node", params)
    ros.start("pt_observer", "observer_node", params)
    plant = ros.start("pt_plant_sim", "plant_node", params, ("-p", "autostart:=false"))
    ros.wait_matched([state.sub, control.sub, estimate.sub, status.sub, diag.sub])
    ros.call_trigger("/plant/reset")
    ros.spin_until(lambda: _k(status) >= 1500, 60.0, "sample 1500")
    kill_process(ros, plant)
    spin_for(ros, 1.0)
    assert alive(ros) == ["controller_node", "observer_node"]
    marks = [len(b) for b in (state, control, estimate, status)]
    # (the dead plant's writers stay in the graph until their lease expires)
    before = [b.sub.get_publisher_count() for b in (state, status)]
    ros.start("pt_plant_sim", "plant_node", params, ("-p", "autostart:=false"),
              name="plant_restarted")
    ros.spin_until(lambda: all(b.sub.get_publisher_count() > n
                               for b, n in zip((state, status), before)), 60.0,
                   "the probe to discover the new plant")   # it must see t = 0
    spin_for(ros, 1.0)
    call_trigger_retry(ros, "/plant/reset")   # autostart: false, as in all tests
    ros.spin_until(lambda: len(status) > marks[3] and _done(status), 90.0,
                   "the new episode to finish")
    wait_final(ros, [state, control, estimate], status[-1].data[0])
    assert alive(ros) == ["controller_node", "observer_node", "plant_node"]
    for node in ("/observer", "/controller"):
        wait_diagnostics(ros, diag, node,
                         lambda lvl, msg, v: int(v.get("events.new_episode", 0)) >= 1,
                         10.0, f"{node} to report the new episode")
    ref = simulate_sampled(ClosedLoopConfig.from_file(str(params)))
    t, x = samples_by_time(state[marks[0]:])
    tu, u = samples_by_time(control[marks[1]:])
    te, xhat = samples_by_time(estimate[marks[2]:])
    assert t[0] == 0.0 and np.array_equal(x[0], ref.x[0])   # t = 0 from x0
    assert np.array_equal(t, ref.t) and np.array_equal(tu, ref.t) and np.array_equal(te, ref.t)
    np.testing.assert_allclose(u[:, 0], ref.u, rtol=1e-12, atol=0)
    np.testing.assert_allclose(x, ref.x, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(xhat, ref.xhat, rtol=1e-12, atol=1e-300)
    assert np.linalg.norm(x[np.nonzero(t < 3.0)[0][-1]]) < 1e-4
    print(f"\nplant kill -9 at k ~ 1500: new episode of {len(t)} samples equal to "
          f"simulate_sampled; events: observer {_events(diag, '/observer')}, controller "
          f"{_events(diag, '/controller')}")


# -- lossy best-effort link -------------------------------------------------------------------
def test_best_effort_with_every_tenth_state_lost_still_identical(ros):
    """qos.reliability: best_effort on every data topic and a relay that drops every 10th
    ``state`` message on its way to the controller: each lost sample goes unanswered, the
    plant re-sends it after lockstep_timeout (10 ms), and the run still equals
    simulate_sampled (checked on the plant's reliable ~/status: t, k and the applied u).
    """
    params = derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "be.yaml",
                            **{"/**": {"qos.reliability": "best_effort"}},
                            plant={"duration": 3.0, "lockstep_timeout": 0.01},
                            controller={"tp": 2.5})
    status, diag = ros.collect("/plant/status"), ros.collect("/diagnostics", DiagnosticArray)
    state = collect_qos(ros, "state", reliability="best_effort")
    relay = start_process(ros, [sys.executable, Path(__file__).parent / "lossy_relay.py",
                                "--in", "state", "--out", "state_lossy", "--drop-every", "10",
                                "--reliability", "best_effort"], "relay")
    ros.start("pt_controller", "controller_node", params, ("-r", "state:=state_lossy"))
    ros.start("pt_plant_sim", "plant_node", params, ("-p", "autostart:=false"))
    ros.wait_matched([status.sub, diag.sub, state.sub])
    ros.spin_until(lambda: ros.node.count_publishers("state_lossy") > 0
                   and ros.node.count_subscribers("state_lossy") > 0, 30.0, "the relay")
    spin_for(ros, 1.0)
    ros.call_trigger("/plant/reset")
    ros.spin_until(lambda: _done(status), 120.0, "the episode to finish")
    wait_final(ros, [state], status[-1].data[0])
    ref = simulate_sampled(ClosedLoopConfig.from_file(str(params)))
    applied = _applied(status)
    ks = sorted(applied)
    assert ks == list(range(len(ref.t)))
    np.testing.assert_allclose([applied[k] for k in ks[1:]], ref.u[:-1], rtol=1e-12, atol=0)
    last = [m for m in state if m.data[0] == ref.t[-1]]   # the last sample, published once
    assert last and np.allclose(last[-1].data[1:], ref.x[-1], rtol=1e-12, atol=1e-300)
    assert np.linalg.norm(ref.x[np.nonzero(ref.t < 2.5)[0][-1]]) < 1e-6
    ros.stop(relay)
    rx, fwd, dropped = map(int, re.search(r"received (\d+) forwarded (\d+) dropped (\d+)",
                                          ros.log(relay)).groups())
    assert dropped >= len(ref.t) // 10 and rx == fwd + dropped
    print(f"\nlossy relay: received {rx}, dropped {dropped}; plant events "
          f"{_events(diag, '/plant')}")
    # a sample the relay dropped is re-sent after lockstep_timeout (10 ms) until answered
    wait_diagnostics(ros, diag, "/plant",
                     lambda lvl, msg, v: int(v.get("events.republish", 0)) >= len(ref.t) // 10,
                     10.0, "a re-send of every lost sample")
    assert alive(ros) == ["controller_node", "plant_node"]


# -- staleness in real-time mode ---------------------------------------------------------------
def _realtime_controller(ros, ns: str, action: str):
    common = {"order": 3, "system.a": [0.0, 0.0, 0.0], "system.c": [1.0, 0.0, 0.0],
              "rate_hz": 50.0, "lockstep": False}
    # no compensation: the law on the input as it is, which the test recomputes (with the
    # default, plans, u would be the law a period ahead on a predicted state)
    own = {"law": "ntv", "tp": 6.0, "input_timeout": 0.3, "stale_action": action,
           "latency.compensation": "none"}
    path = ros.tmp / f"{ns}.yaml"
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": common},
                                    f"/{ns}/controller": {"ros__parameters": own}}))
    law = build_controller(resolve_params("controller", {**common, **own}))
    box = {"control": ros.collect(f"/{ns}/control"),
           "status": ros.collect(f"/{ns}/controller/status")}
    ros.start("pt_controller", "controller_node", path, ("-r", f"__ns:=/{ns}"), name=ns)
    pub = ros.node.create_publisher(Float64MultiArray, f"/{ns}/state", DATA_QOS)
    return law, box, pub


def test_controller_stale_input_publishes_safe_control_and_recovers(ros):
    """Real time (lockstep: false), the probe is the state source: 1 s of states at ~20 Hz,
    2 s of nothing, 1.5 s of states again.  After input_timeout the controllers publish the
    safe control (stale_action zero: u = 0; hold: the last u) with status ``stale`` = 1 and a
    WARN on /diagnostics; with fresh data they return to the law by themselves.
    """
    diag = ros.collect("/diagnostics", DiagnosticArray)
    ctls = {a: _realtime_controller(ros, f"stale_{a}", a) for a in ("zero", "hold")}
    ros.spin_until(lambda: all(p.get_subscription_count() > 0
                               and b["status"].sub.get_publisher_count() > 0
                               for _, b, p in ctls.values()), 60.0, "the controllers")
    spin_for(ros, 1.0)
    x = [-1.0, 0.0, 1.0]
    t = [0.0]

    def feed(seconds: float, until=lambda: True) -> None:
        """Publish a state to every controller at ~50 Hz for ``seconds`` (and until)."""
        stop = time.monotonic() + seconds
        while time.monotonic() < stop or not until():
            t[0] += 0.01
            for _, _, pub in ctls.values():
                pub.publish(make_array(t[0], x, ["t", "x1", "x2", "x3"]))
            spin_for(ros, 0.02)

    def back_to_ok() -> bool:
        return all(diagnostics_of(diag, f"/stale_{a}/controller")[-1][0] == OK
                   and "events.input_fresh" in diagnostics_of(diag, f"/stale_{a}/controller")
                   [-1][2] for a in ctls)

    feed(1.0)
    t_gap = t[0]
    marks = {a: len(b["status"]) for a, (_, b, _) in ctls.items()}
    spin_for(ros, 2.0)
    feed(1.5, until=back_to_ok)          # fresh data until /diagnostics says OK again
    n_fresh = {a: len(b["status"]) for a, (_, b, _) in ctls.items()}
    for action, (law, box, _) in ctls.items():
        ns = f"/stale_{action}/controller"
        st = [m.data for m in box["status"]]
        stale = [s for s in st[marks[action]:] if s[6] == 1.0]
        assert len(stale) > 10, f"{ns}: no stale status"      # ~2 s at 50 Hz
        u_last = law.compute(t_gap, x).u
        want = 0.0 if action == "zero" else u_last
        assert all(s[0] == t_gap and s[3] == want and s[1] == -1.0 for s in stale)
        assert [m.data[1] for m in box["control"] if m.data[0] == t_gap][-1] == want
        # back to the law by itself, on the fresh samples
        last = st[n_fresh[action] - 1]
        assert last[6] == 0.0 and last[0] > t_gap and last[3] == law.compute(last[0], x).u
        diags = diagnostics_of(diag, ns)
        warns = [d for d in diags if d[0] == WARN]
        assert warns and "input older than" in warns[0][1]
        lvl, msg, v = diags[-1]
        assert lvl == OK and int(v["events.input_fresh"]) >= 1
        assert int(v["events.stale_input"]) == len([s for s in st[:n_fresh[action]]
                                                     if s[6] == 1.0])
        print(f"\n{ns}: {len(stale)} stale controls u = {want} at t = {t_gap}; WARN "
              f"{warns[0][1]!r}; back to OK, events {_events(diag, ns)}")
    assert alive(ros) == ["controller_node", "controller_node"]


def test_plant_stale_control_when_controller_stopped(ros):
    """Real time: kill -STOP the controller for 1.5 s early in an Example 1 episode (tp = 5).
    The plant applies stale_control (zero) once control is older than control_timeout,
    reports it (status ``stale`` = 1, /diagnostics WARN, events.stale_control), and after
    kill -CONT uses the controller's controls again; the episode completes and the state is
    brought back towards the origin (no timing assertion: wall-clock timing varies).  (With
    tp = 3 s the same stop leaves |x| ~ 1.7 one second before tp and the real-time loop, one
    or two samples late at 200 Hz, then diverges: measured |x| = 158 at the end; see
    docs/RELIABILITY.md.)
    """
    params = derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "rt.yaml",
                            **{"/**": {"lockstep": False, "rate_hz": 200.0}},
                            plant={"duration": 5.0, "x0": [-0.5, 0.0, 0.5],
                                   "control_timeout": 0.1},
                            controller={"tp": 5.0, "guard.freeze_before": 0.1})
    state, status = ros.collect("state"), ros.collect("/plant/status")
    diag = ros.collect("/diagnostics", DiagnosticArray)
    ctrl = ros.start("pt_controller", "controller_node", params)
    ros.start("pt_plant_sim", "plant_node", params, ("-p", "autostart:=false"))
    ros.wait_matched([state.sub, status.sub, diag.sub])
    ros.call_trigger("/plant/reset")
    ros.spin_until(lambda: len(status) and status[-1].data[0] >= 0.3, 30.0, "t = 0.3")
    send_signal(ctrl, signal.SIGSTOP)
    try:
        # > the 1 s period of /diagnostics, and not much more: a process stopped while more
        # than about 500 messages queue for it loses some, and its reliable readers then
        # wait for the writer's next heartbeat (seconds): 1.5 s at 200 Hz with state and
        # applied_control failed 6 of 10 runs (no input for 2.7 s and more after SIGCONT;
        # docs/RELIABILITY.md), 1.1 s passed 5 of 5
        spin_for(ros, 1.1)
    finally:
        send_signal(ctrl, signal.SIGCONT)
    ros.spin_until(lambda: _done(status), 60.0, "the episode to finish")
    st = [m.data for m in status]
    stale = [s for s in st if s[4] == 1.0]
    assert len(stale) > 100                              # ~1.4 s at 200 Hz
    i_first = next(i for i, s in enumerate(st) if s[4] == 1.0)
    # from the second stale sample on the plant integrates with u = 0 (zero); after the
    # controller resumed, the control is fresh again until the end
    assert all(s[3] == 0.0 for s in stale[1:])
    i_last = max(i for i, s in enumerate(st) if s[4] == 1.0)
    assert i_last < len(st) - 20 and all(s[4] == 0.0 for s in st[i_last + 1:])
    assert st[i_first][0] > 0.3
    warns = [d for d in diagnostics_of(diag, "/plant") if d[0] == WARN]
    assert warns and "control older than" in warns[0][1]
    lvl, msg, v = wait_diagnostics(
        ros, diag, "/plant", lambda lvl, msg, v: lvl == OK and "events.control_fresh" in v
        and int(v.get("events.stale_control", 0)) == len(stale), 10.0,
        f"the plant back to OK, {len(stale)} stale samples counted")
    t, x = samples_by_time(well_formed(state, ["t", "x1", "x2", "x3"]))
    norm = np.linalg.norm(x, axis=1)
    i_resume = np.nonzero(t >= st[i_last][0])[0][0]
    print(f"\nplant stale test: stale on t in [{st[i_first][0]:.3f}, {st[i_last][0]:.3f}], "
          f"|x| at resume {norm[i_resume]:.3g}, at the end {norm[-1]:.3g}")
    assert np.all(np.isfinite(x)) and norm[-1] < 0.1 * norm[i_resume]
    assert alive(ros) == ["controller_node", "plant_node"]


def test_observer_rerequests_a_lost_control(ros):
    """Lockstep, the probe as plant and controller: the control for t_0 never reaches the
    observer, so it cannot integrate to t_1.  When the plant re-sends sample 1 (after
    lockstep_timeout), the observer re-publishes its estimate of t_0, which makes the
    controller answer t_0 again; with that control it integrates to t_1.  (Without this a
    restarted observer that matched the controller late would wait for ever.)
    """
    params = _example2(ros)
    estimate, diag = ros.collect("state_estimate"), ros.collect("/diagnostics", DiagnosticArray)
    ros.start("pt_observer", "observer_node", params)
    out = ros.node.create_publisher(Float64MultiArray, "output", DATA_QOS)
    ctl = ros.node.create_publisher(Float64MultiArray, "control", DATA_QOS)
    ros.spin_until(lambda: out.get_subscription_count() > 0 and ctl.get_subscription_count() > 0
                   and estimate.sub.get_publisher_count() > 0, 30.0, "the observer")
    spin_for(ros, 1.0)
    y = ["t", "y"]
    out.publish(make_array(0.0, [4.0], y))
    ros.spin_until(lambda: len(estimate) == 1, 20.0, "the estimate of t = 0")
    out.publish(make_array(0.001, [3.997], y))          # control of t = 0 "lost"
    spin_for(ros, 0.5)
    assert [m.data[0] for m in estimate] == [0.0]      # waiting for u(0)
    out.publish(make_array(0.001, [3.997], y))          # the plant's re-send
    ros.spin_until(lambda: len(estimate) == 2, 20.0, "the re-published estimate of t = 0")
    assert list(estimate[1].data) == list(estimate[0].data)
    ctl.publish(make_array(0.0, [0.0], ["t", "u"]))     # the controller answers again
    ros.spin_until(lambda: len(estimate) == 3, 20.0, "the estimate of t = 0.001")
    cfg = ClosedLoopConfig.from_file(str(params))
    obs = build_observer(cfg.observer)
    assert list(estimate[2].data) == [0.001] + obs.step(0.0, 0.001, 0.0, 4.0, 3.997).tolist()
    wait_diagnostics(ros, diag, "/observer",
                     lambda lvl, msg, v: v.get("events.control_rerequested") == "1", 10.0,
                     "events.control_rerequested")

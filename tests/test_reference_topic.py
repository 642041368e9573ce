"""Setpoints and trajectories through the controller node (issue 11): ``ros2 param set
reference.setpoint`` mid-run against pt_core's run with the same change at the same sample,
the ``reference`` topic tracked after tp, and bad reference input dropped by cause.

The test plays the plant (pt_core's ``CanonicalPlant.step``, as ``simulate_sampled`` does)
in lockstep: it publishes the state of sample k, waits for the control stamped k, steps.
"""

from __future__ import annotations

import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import Float64MultiArray

from pt_core.config import ClosedLoopConfig, build_plant
from pt_core.reference import stream_labels
from pt_core.simulate import sample_time, simulate_sampled
from pt_ros_common.messages import field_labels, make_array
from pt_ros_common.qos import DATA_QOS
from pt_ros_common.testing import derived_params
from ros_harness import CONFIG, wait_diagnostics


class _Loop:
    """controller_node on ``params``, its plant stepped by the test."""

    def __init__(self, ros, params) -> None:
        self.ros = ros
        self.cfg = ClosedLoopConfig.from_file(str(params))
        self.plant, self.x = build_plant(self.cfg.plant)
        self.n = self.plant.n
        self.rate = self.cfg.plant["rate_hz"]
        self.control = ros.collect("control")
        self.diag = ros.collect("/diagnostics", DiagnosticArray)
        self.pub = ros.node.create_publisher(Float64MultiArray, "state", DATA_QOS)
        self.ref_pub = ros.node.create_publisher(Float64MultiArray, "reference", DATA_QOS)
        self.proc = ros.start("pt_controller", "controller_node", params)
        ros.wait_matched([self.control.sub])
        ros.spin_until(lambda: self.pub.get_subscription_count() > 0
                       and self.ref_pub.get_subscription_count() > 0, 30.0, "controller inputs")
        self.labels = field_labels("x", self.n)
        self.t, self.xs, self.u = [], [], []

    def step(self, k: int) -> float:
        t = sample_time(k, self.rate)
        m = len(self.control)
        self.pub.publish(make_array(t, list(self.x), self.labels))
        self.ros.spin_until(lambda: len(self.control) > m and self.control[-1].data[0] == t,
                            20.0, f"control for t = {t}")
        u = self.control[-1].data[1]
        self.t.append(t)
        self.xs.append(self.x.copy())
        self.u.append(u)
        self.x = self.plant.step(self.x, u, t, 1.0 / self.rate)
        return u


def test_param_set_reference_setpoint_mid_run_equals_pt_core(cli):
    """Lockstep, example 1: ``ros2 param set /controller reference.setpoint 1.5`` before
    sample k0; the recorded u equals pt_core's run with ``changes={k0: ...}`` (1e-12), and
    the new segment reaches 1.5 at t_k0 + tp.
    """
    ros = cli.ros
    params = derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "p.yaml",
                            controller={"tp": 2.0, "guard.freeze_before": 0.01})
    loop = _Loop(ros, params)
    k0, steps = 700, 2900
    for k in range(steps + 1):
        if k == k0:
            res = cli.run("param", "set", "/controller", "reference.setpoint", "1.5")
            assert res.stdout.strip() == "Set parameter successful", res.stdout + res.stderr
        loop.step(k)
    ref = simulate_sampled(loop.cfg, steps / loop.rate,
                           changes={k0: {"controller": {"reference.setpoint": 1.5}}})
    u = np.array(loop.u)
    diff = np.max(np.abs(u - ref.u) / np.maximum(np.abs(ref.u), 1e-300))
    print(f"\nmax relative |u - u_pt_core| = {diff:.3g} over {u.size} samples")
    assert diff <= 1e-12                                  # measured 0 (the same calls)
    assert set(ref.segment_start[k0:]) == {sample_time(k0, loop.rate)}
    i = k0 + 1999                                         # last sample before t_k0 + tp
    e = np.array(loop.xs[i]) - [1.5, 0.0, 0.0]
    print(f"||e|| at t = {loop.t[i]} (last sample before {loop.t[k0]} + tp): "
          f"{np.linalg.norm(e):.3g}")
    assert np.linalg.norm(e) < 1e-6                       # measured (pt_core) 9.1e-10
    # a rejected schedule keeps the law: the reason names the rule
    res = cli.run("param", "set", "/controller", "reference.times", "[0.0, 1.0]")
    said = res.stdout + res.stderr
    assert "reference.values: must have the same length as reference.times" in said, said
    assert loop.step(steps + 1) == simulate_sampled(
        loop.cfg, (steps + 1) / loop.rate,
        changes={k0: {"controller": {"reference.setpoint": 1.5}}}).u[-1]


def _sine(t: float, A: float, w: float, n: int) -> list[float]:
    """r, r', .., r^(n) of A sin(w t), written out (not pt_core's)."""
    return [A * w ** i * math.sin(w * t + i * math.pi / 2) for i in range(n + 1)]


def test_reference_topic_tracked_after_tp_and_bad_samples_dropped(ros):
    """n = 2 (the double integrator), 1 kHz lockstep: the test streams r = 0.2 sin(2 pi 0.05 t)
    with r', r'' ahead of the loop; ||x - (r, r')|| < 1e-6 from tp on.  A NaN sample, a
    sample without r'' (labels t,r,r_d1) and a repeated time are dropped with their cause
    on /diagnostics, and the loop keeps the last good reference.
    """
    tp, A, f = 1.5, 0.2, 0.05
    params = derived_params(CONFIG / "example5_tracking.yaml", ros.tmp / "p.yaml",
                            plant={"x0": [0.3, 0.0], "duration": 4.0},
                            controller={"tp": tp, "ntv.k": 5.0, "ntv.k_post": 4.0,
                                        "reference.sine.amplitude": 0.0},
                            **{"/**": {"system.a": [0.0, 0.0]}})
    loop = _Loop(ros, params)
    w, n, steps, ahead = 2 * math.pi * f, loop.n, 3000, 50
    full = stream_labels(n, True)
    for k in range(ahead):
        ts = sample_time(k, loop.rate)
        loop.ref_pub.publish(make_array(ts, _sine(ts, A, w, n), full))
    for k in range(steps + 1):
        ts = sample_time(k + ahead, loop.rate)
        if k == 1200:                                        # NaN: dropped, the good one follows
            loop.ref_pub.publish(make_array(ts, [float("nan")] * (n + 1), full))
        if k == 1400:                                        # r'' missing for n = 2
            loop.ref_pub.publish(make_array(ts, [0.0, 0.0], ["t", "r", "r_d1"]))
        loop.ref_pub.publish(make_array(ts, _sine(ts, A, w, n), full))
        if k == 1600:                                        # a repeated sample time
            loop.ref_pub.publish(make_array(ts, [5.0] * (n + 1), full))
        loop.step(k)
    t = np.array(loop.t)
    x = np.array(loop.xs)
    r = np.array([_sine(tk, A, w, n)[:n] for tk in t])
    norm_e = np.linalg.norm(x - r, axis=1)
    i = int(np.nonzero(t < tp)[0][-1])
    print(f"\n||e|| at the last sample before tp: {norm_e[i]:.3g}; max after tp "
          f"{norm_e[t >= tp].max():.3g}")
    # pt_core's sine reference with these parameters: 1.8e-10 at tp, 2.5e-7 after (the
    # zero-order hold of r'' over a sample); the bound is the issue's
    assert norm_e[i] < 1e-6
    assert norm_e[t >= tp].max() < 1e-6

    def counted(lvl, msg, v):
        return (v.get("dropped.reference:non_finite") == "1"
                and v.get("dropped.reference:labels") == "1"
                and v.get("dropped.reference:time_not_increasing") == "1")
    wait_diagnostics(ros, loop.diag, "/controller", counted, 10.0,
                     "the controller to count the bad reference samples by cause")
    assert loop.proc.poll() is None


def test_a_law_that_cannot_track_drops_reference_samples_and_runs_as_pt_core(ros, tmp_path):
    """``law: linear`` (no reference): well-formed ``reference`` samples, published mid-run,
    are dropped and counted as ``dropped.reference:law_linear_cannot_track``; every control
    equals pt_core's run without them bit for bit; ``reference.setpoint`` set through the
    parameter service is refused with the rule, and the run stays pt_core's.
    """
    import yaml
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    params = tmp_path / "linear.yaml"
    params.write_text(yaml.safe_dump({
        "/**": {"ros__parameters": {"order": 3, "system.a": [0.0, 0.0, 0.0],
                                    "system.c": [1.0, 0.0, 0.0], "rate_hz": 1000.0}},
        "/**/plant": {"ros__parameters": {"x0": [-1.0, 0.0, 1.0], "duration": 1.0}},
        "/**/controller": {"ros__parameters": {"law": "linear", "linear.k": 0.5}}}))
    loop = _Loop(ros, params)
    client = AsyncParameterClient(ros.node, "controller")
    ros.spin_until(client.services_are_ready, 30.0, "the controller's parameter services")
    full = stream_labels(loop.n, True)
    steps, sent = 600, 0
    for k in range(steps + 1):
        if k % 100 == 50:                  # a setpoint, then a stream with derivatives
            loop.ref_pub.publish(make_array(sample_time(k, loop.rate), [1.0], ["t", "r"]))
            loop.ref_pub.publish(make_array(sample_time(k + 1, loop.rate),
                                            [0.5] * (loop.n + 1), full))
            sent += 2
        if k == 300:
            fut = client.set_parameters([Parameter("reference.setpoint", value=1.0)])
            ros.spin_until(fut.done, 20.0, "the parameter service's answer")
            res = fut.result().results[0]
            assert not res.successful
            assert "reference: law 'linear' does not track a reference" in res.reason, \
                res.reason
        loop.step(k)
    ref = simulate_sampled(loop.cfg, steps / loop.rate)
    assert ref.u.size == len(loop.u) == steps + 1
    assert np.array_equal(np.array(loop.u), ref.u)       # bit for bit: the same calls
    assert np.array_equal(np.array(loop.xs), ref.x)

    def counted(lvl, msg, v):
        return v.get("dropped.reference:law_linear_cannot_track") == str(sent)
    wait_diagnostics(ros, loop.diag, "/controller", counted, 10.0,
                     f"the controller to count {sent} reference samples it cannot track")
    assert loop.proc.poll() is None

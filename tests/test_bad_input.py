"""Malformed, hostile and extreme inputs to running node processes (issue: reliability).

* Bad messages injected by the test probe into a running lockstep loop (Example 1: controller
  and plant; Example 2: observer too) are dropped, counted by cause on /diagnostics, never reach
  a law or an integrator: the loop stays identical to pt_core's ``simulate_sampled`` and no
  node dies.  The plant validates ``control`` as well (any node on the domain can publish it).
* The singular gain at the message level: states stamped just below tp, at tp, after tp, a
  clock jump, a new episode and a reset, for every law: every published value is finite and
  equals pt_core's law.
* Actuator saturation is reported; the parameter services survive ~200 random set attempts.
"""

from __future__ import annotations

import math
import random
from collections import Counter

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.msg import Parameter as ParameterMsg
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import Float64MultiArray

from pt_core.config import ClosedLoopConfig, build_controller
from pt_core.nodes import node_specs, resolve_params
from pt_core.simulate import sample_time, simulate_sampled
from pt_ros_common.messages import make_array
from pt_ros_common.qos import DATA_QOS
from pt_ros_common.testing import derived_params, samples_by_time
from ros_harness import (CONFIG, alive, diagnostics_of, raw_array, spin_for, wait_diagnostics,
                         wait_final, well_formed)

STATE = ["t", "x1", "x2", "x3"]
NAN, INF = float("nan"), float("inf")


# -- message factories -------------------------------------------------------------------
def bad_messages(labels: list[str], t: float) -> list[tuple[Float64MultiArray, str]]:
    """Malformed messages for a topic with ``labels`` near sample time ``t``, with the cause
    each must be dropped for.
    """
    lab = ",".join(labels)
    good = [t] + [0.5] * (len(labels) - 1)
    return [
        (raw_array(lab, good[:-1]), "length"),                  # a value missing
        (raw_array(lab, good + [0.5]), "length"),               # one too many
        (raw_array("t," + ",".join(f"q{i}" for i in range(len(labels) - 1)), good), "labels"),
        (raw_array(None, good), "labels"),                      # no layout at all
        (raw_array(lab, [t, NAN] + good[2:]), "non_finite"),
        (raw_array(lab, [INF] + good[1:]), "non_finite"),       # sample time Inf
    ]


def _inject(pub, labels, t, expected: Counter, topic: str, backwards: bool = True) -> None:
    for msg, cause in bad_messages(labels, t):
        pub.publish(msg)
        expected[f"{topic}:{cause}"] += 1
    if backwards:  # well-formed, but earlier than the last sample (not 0: not a new episode)
        pub.publish(make_array(0.0005, [1.0] * (len(labels) - 1), labels))
        expected[f"{topic}:time_backwards"] += 1


def _dropped(values: dict[str, str]) -> dict[str, int]:
    return {k[len("dropped."):]: int(v) for k, v in values.items() if k.startswith("dropped.")}


def _injector(ros, topic: str, n_subscribers: int):
    pub = ros.node.create_publisher(Float64MultiArray, topic, DATA_QOS)
    ros.spin_until(lambda: pub.get_subscription_count() >= n_subscribers, 30.0,
                   f"{topic} injector to match {n_subscribers} subscriptions")
    return pub


# -- bad messages in a running lockstep loop ---------------------------------------------------
def test_example1_bad_state_and_control_dropped_loop_unchanged(ros):
    """Malformed ``state`` (to the controller) and ``control`` (to the plant) in a running
    Example 1 loop: dropped and counted by cause; well-formed controls for samples the plant
    has left (what a late duplicate after a re-send is) or has not published are counted and
    never applied; the run equals simulate_sampled exactly.  After the end the plant
    publishes its last sample once and stays silent for many ``lockstep_timeout`` periods.
    """
    # the test's injectors are a second publisher of state and control, declared as such
    params = derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "e1.yaml",
                            plant={"duration": 3.0, "lockstep_timeout": 0.05},
                            controller={"tp": 2.5}, **{"/**": {"expected_publishers": 2}})
    state, control = ros.collect("state"), ros.collect("control")
    status, diag = ros.collect("/plant/status"), ros.collect("/diagnostics", DiagnosticArray)
    ros.start("pt_controller", "controller_node", params)
    ros.start("pt_plant_sim", "plant_node", params, ("-p", "autostart:=false"))
    ros.wait_matched([state.sub, control.sub, status.sub, diag.sub])
    inj_state = _injector(ros, "state", 2)        # controller + this probe
    inj_control = _injector(ros, "control", 2)    # plant + this probe
    spin_for(ros, 1.0)                            # writer side of the matching
    ros.call_trigger("/plant/reset")
    to_ctrl, to_plant = Counter(), Counter()
    for k_inject in (800, 1800):
        ros.spin_until(lambda: len(status) and status[-1].data[1] >= k_inject, 60.0,
                       f"sample {k_inject}")
        t = status[-1].data[0]
        _inject(inj_state, STATE, t, to_ctrl, "state")
        _inject(inj_control, ["t", "u"], t, to_plant, "control", backwards=False)
        # well-formed and far too large, for a sample time the plant has not published and
        # for two it has left (the one before and the first): counted, never applied
        k = round(t * 1000.0)
        inj_control.publish(make_array(t + 10.0123456, [1e6], ["t", "u"]))
        for k_past in (k - 1, 0):
            inj_control.publish(make_array(sample_time(k_past, 1000.0), [1e6], ["t", "u"]))
    ros.spin_until(lambda: status[-1].data[2] == 1.0, 90.0, "the episode to finish")
    wait_final(ros, [state, control], 3.0)
    # silent after the end: 2 more reports of the plant (>= 1 s, 20 lockstep_timeout periods)
    for _ in range(2):
        wait_diagnostics(ros, diag, "/plant", lambda level, msg, v: True, 10.0,
                         "a report of the plant after the end", skip=len(diag))
    assert sum(m.data[2] == 1.0 for m in status) == 1, "done = 1 published more than once"
    assert [m.data[0] for m in state].count(3.0) == 1, "the last sample published again"
    # the probe's state box has the injector's messages too, and two writers keep no order
    # between them (an injected t = 0.0005 arrived after the plant's last sample once)
    assert status[-1].data[0] == 3.0
    assert max(m.data[0] for m in state if np.isfinite(m.data[0])) == 3.0

    def counted(want):
        return lambda level, msg, v: _dropped(v) == dict(want)
    lvl, msg, _ = wait_diagnostics(ros, diag, "/controller", counted(to_ctrl), 10.0,
                                   f"controller diagnostics to report {dict(to_ctrl)}")
    assert lvl == DiagnosticStatus.WARN[0] and "dropped" in msg

    def past_and_unpublished(v) -> bool:
        # the injected ones at least (a late answer to a re-sent sample counts there too)
        return (int(v.get("events.control_for_past_sample", "0")) >= 4
                and int(v.get("events.control_for_unpublished_sample", "0")) >= 2)

    # one report with every count: a report can fall between the callbacks of one
    # injection (a CI run matched one with the drops of both but 2 past-sample controls)
    lvl, msg, v = wait_diagnostics(
        ros, diag, "/plant", lambda lvl, msg, v: counted(to_plant)(lvl, msg, v)
        and past_and_unpublished(v), 10.0,
        f"plant diagnostics to report {dict(to_plant)}, 4 past and 2 unpublished samples")
    assert lvl == DiagnosticStatus.WARN[0] and "dropped" in msg
    assert v["dds.profiles_file"].endswith("fastdds_deep_history.xml")   # depth as asked
    print(f"\nplant: {msg!r} {dict(to_plant)}; controller: {dict(to_ctrl)}")
    assert alive(ros) == ["controller_node", "plant_node"]
    # the loop never saw them: identical to pt_core
    ref = simulate_sampled(ClosedLoopConfig.from_file(str(params)))
    t, x = samples_by_time(well_formed(state, STATE, 1000.0))
    tu, u = samples_by_time([m for m in well_formed(control, ["t", "u"], 1000.0)
                             if m.data[0] <= 3.0])
    assert np.array_equal(t, ref.t) and np.array_equal(tu, ref.t)
    np.testing.assert_allclose(u[:, 0], ref.u, rtol=1e-12, atol=0)
    np.testing.assert_allclose(x, ref.x, rtol=1e-12, atol=1e-300)
    assert np.linalg.norm(x[np.nonzero(t < 2.5)[0][-1]]) < 1e-6


def test_example2_bad_output_estimate_and_control_dropped_loop_unchanged(ros):
    """Example 2 (three processes): malformed ``output`` and ``control`` reach the observer,
    malformed ``state_estimate`` the controller, malformed ``control`` the plant.
    """
    params = derived_params(CONFIG / "example2_output_feedback.yaml", ros.tmp / "e2.yaml",
                            plant={"duration": 3.5}, observer={"T": 2.0},
                            controller={"tp": 3.0}, **{"/**": {"expected_publishers": 2}})
    est_labels = ["t", "xhat1", "xhat2"]
    state, control = ros.collect("state"), ros.collect("control")
    estimate = ros.collect("state_estimate")
    status, diag = ros.collect("/plant/status"), ros.collect("/diagnostics", DiagnosticArray)
    ros.start("pt_controller", "controller_node", params)
    ros.start("pt_observer", "observer_node", params)
    ros.start("pt_plant_sim", "plant_node", params, ("-p", "autostart:=false"))
    ros.wait_matched([state.sub, control.sub, estimate.sub, status.sub, diag.sub])
    inj_output = _injector(ros, "output", 1)           # observer
    inj_estimate = _injector(ros, "state_estimate", 2)  # controller + probe
    inj_control = _injector(ros, "control", 3)         # plant + observer + probe
    spin_for(ros, 1.0)
    ros.call_trigger("/plant/reset")
    to_obs, to_ctrl, to_plant = Counter(), Counter(), Counter()
    for k_inject in (700, 2500):                       # before and after T
        ros.spin_until(lambda: len(status) and status[-1].data[1] >= k_inject, 60.0,
                       f"sample {k_inject}")
        t = status[-1].data[0]
        _inject(inj_output, ["t", "y"], t, to_obs, "output")
        _inject(inj_estimate, est_labels, t, to_ctrl, "state_estimate")
        before = Counter(to_plant)
        _inject(inj_control, ["t", "u"], t, to_plant, "control", backwards=False)
        to_obs.update(to_plant - before)               # the observer hears control too
    ros.spin_until(lambda: status[-1].data[2] == 1.0, 90.0, "the episode to finish")
    wait_final(ros, [state, control, estimate], 3.5)
    for node, want in (("/observer", to_obs), ("/controller", to_ctrl), ("/plant", to_plant)):
        wait_diagnostics(ros, diag, node, lambda lvl, msg, v, w=want: _dropped(v) == dict(w),
                         10.0, f"{node} diagnostics to report {dict(want)}")
    assert alive(ros) == ["controller_node", "observer_node", "plant_node"]
    ref = simulate_sampled(ClosedLoopConfig.from_file(str(params)))
    t, x = samples_by_time(well_formed(state, ["t", "x1", "x2"], 1000.0))
    te, xhat = samples_by_time(well_formed(estimate, est_labels, 1000.0))
    _, u = samples_by_time(well_formed(control, ["t", "u"], 1000.0))
    assert np.array_equal(t, ref.t) and np.array_equal(te, ref.t)
    np.testing.assert_allclose(u[:, 0], ref.u, rtol=1e-12, atol=0)
    np.testing.assert_allclose(xhat, ref.xhat, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(x, ref.x, rtol=1e-12, atol=1e-300)
    assert np.linalg.norm(x[np.nonzero(t < 3.0)[0][-1]]) < 1e-4


# -- probe-driven controllers: the singular gain and saturation at the message level ----------
TP = 2.0
COMMON = {"order": 3, "system.a": [0.0, 0.0, 0.0], "system.c": [1.0, 0.0, 0.0],
          "rate_hz": 1000.0}
LAWS = {
    "ntv1": {"law": "ntv", "ntv.r": 1, "ntv.k": 6.0, "tp": TP, "guard.freeze_before": 0.0},
    "ntv1_guard": {"law": "ntv", "ntv.r": 1, "ntv.k": 6.0, "tp": TP,
                   "guard.freeze_before": 0.01, "guard.switch_before": 0.005},
    "ntv0": {"law": "ntv", "ntv.r": 0, "ntv.k": 0.5, "ntv.h_a": 0.01, "ntv.h_b": 0.01,
             "tp": TP},
    "smc": {"law": "smc", "smc.k": 4.0, "smc.dbar": [0.1, 0.03, 0.01, 0.0], "tp": TP,
            "guard.freeze_before": 0.0},
    "linear": {"law": "linear"},
    "song2017": {"law": "song2017", "tp": TP, "guard.freeze_before": 0.0},
}
STATES = [[-1.0, 0.0, 1.0], [1e3, -1e3, 1e3], [1e-300, -1e-300, 1e-300],
          [1e300, -1e300, 1e300]]
# just below tp, at tp, after tp, a forward clock jump, then a new episode (t = 0)
TIMES = [0.0, 1.0, TP - 1e-3, TP - 1e-9, TP - 1e-12, math.nextafter(TP, 0.0), TP,
         TP + 1e-12, TP + 5.0, 1e9]


class ProbedController:
    """A controller_node process in namespace ``ns``, fed state samples by the test."""

    def __init__(self, ros, ns: str, overrides: dict) -> None:
        self.ros, self.ns = ros, ns
        path = ros.tmp / f"{ns}.yaml"
        path.write_text(yaml.safe_dump({"/**": {"ros__parameters": COMMON},
                                        f"/{ns}/controller": {"ros__parameters": overrides}}))
        self.law = build_controller(resolve_params("controller", {**COMMON, **overrides}))
        self.control = ros.collect(f"/{ns}/control")
        self.status = ros.collect(f"/{ns}/controller/status")
        self.proc = ros.start("pt_controller", "controller_node", path,
                              ("-r", f"__ns:=/{ns}"), name=ns)
        self.pub = ros.node.create_publisher(Float64MultiArray, f"/{ns}/state", DATA_QOS)
        self.expected: list[tuple[float, list[float]]] = []   # (t, status values)
        self.backwards = 0
        self.last_t = None

    def ready(self) -> bool:
        return (self.pub.get_subscription_count() > 0 and self.control.sub.get_publisher_count()
                > 0 and self.status.sub.get_publisher_count() > 0)

    def send(self, t: float, x: list[float]) -> None:
        """Publish a state and record what the node must answer (the rules of Health.accept:
        an earlier sample time is dropped unless it is 0; a repeated one is answered).
        """
        self.pub.publish(make_array(t, x, STATE))
        if self.last_t is not None and t < self.last_t and t != 0.0:
            self.backwards += 1
            return
        self.last_t = t
        out = self.law.compute(t, x)
        if not all(math.isfinite(v) for v in out):
            out = out._replace(u=0.0, u_raw=0.0)
        self.expected.append((t, [float(out.phase), out.mu, out.u, out.u_raw,
                                  float(out.saturated), 0.0]))

    def reset(self) -> None:
        self.ros.call_trigger(f"/{self.ns}/controller/reset")
        self.last_t = None

    def complete(self) -> bool:
        return (len(self.control) >= len(self.expected)
                and len(self.status) >= len(self.expected))


def _drive(ctl: ProbedController) -> None:
    for x in STATES:
        for t in TIMES:
            ctl.send(t, x)
        ctl.send(0.0, x)                # time restarts: a new episode
        ctl.send(TP - 1e-12, x)
        ctl.send(1.0, x)                # backwards, not 0: dropped
        ctl.send(TP - 1e-12, x)         # repeated sample time: answered again


def _check_answers(ctl: ProbedController) -> None:
    got_u = [(m.data[0], m.data[1]) for m in ctl.control]
    got_st = [list(m.data) for m in ctl.status]
    assert len(got_u) == len(ctl.expected) == len(got_st), ctl.ns
    for (t, st), (tu, u), s in zip(ctl.expected, got_u, got_st):
        assert all(math.isfinite(v) for v in s) and math.isfinite(u) and math.isfinite(tu)
        assert tu == t and s[0] == t and u == st[2], (ctl.ns, t, u, st)
        assert s[1:] == st, (ctl.ns, t, s, st)


def test_singular_gain_every_law_publishes_only_finite_values(ros):
    """Six controllers (ntv r = 1 without and with guard, ntv r = 0, smc, linear, song2017)
    fed x from 1e-300 to 1e300 at t = 0, tp - 1e-3 ... tp - 1e-12, tp, tp + 5, 1e9, a new
    episode at 0, a backwards time, a repeated time and a ~/reset mid-episode.
    """
    diag = ros.collect("/diagnostics", DiagnosticArray)
    ctls = [ProbedController(ros, ns, over) for ns, over in LAWS.items()]
    ros.spin_until(lambda: all(c.ready() for c in ctls), 60.0, "the controllers to match")
    spin_for(ros, 1.0)
    for c in ctls:
        _drive(c)
    ros.spin_until(lambda: all(c.complete() for c in ctls), 30.0, "all answers")
    for c in ctls:
        c.reset()                       # ~/reset mid-episode, then t jumps around again
        for t in (TP - 1e-12, 0.5, TP + 1.0):
            c.send(t, STATES[0])
    ros.spin_until(lambda: all(c.complete() for c in ctls), 30.0, "the answers after reset")
    spin_for(ros, 0.5)                  # nothing more than expected arrives
    for c in ctls:
        _check_answers(c)
        lvl, msg, v = wait_diagnostics(
            ros, diag, f"/{c.ns}/controller",
            lambda lvl, msg, v, c=c: v.get("dropped.state:time_backwards") == str(c.backwards)
            and "events.reset" in v, 10.0, f"{c.ns} diagnostics")
        assert int(v["events.new_episode"]) >= len(STATES)
    # song2017 overflows for |x| = 1e300 at mu = 1e9: published as 0 and reported
    v = diagnostics_of(diag, "/song2017/controller")[-1][2]
    assert int(v.get("events.non_finite_u", "0")) > 0
    assert alive(ros) == ["controller_node"] * len(ctls)


def test_saturation_reported_in_status_and_diagnostics(ros):
    """u_max = 0.5: |u| <= 0.5 on the wire, status ``saturated`` = 1 exactly where
    |u_raw| > u_max, events.saturated on /diagnostics counts them.
    """
    diag = ros.collect("/diagnostics", DiagnosticArray)
    c = ProbedController(ros, "sat", {"law": "ntv", "tp": TP, "u_max": 0.5})
    ros.spin_until(c.ready, 60.0, "the controller to match")
    spin_for(ros, 1.0)
    for i, t in enumerate(np.arange(0.0, 3.0, 0.1)):
        c.send(float(t), [0.2 * i - 3.0, 0.5, -0.1 * i])
    ros.spin_until(c.complete, 30.0, "all answers")
    _check_answers(c)
    sat = [m.data for m in c.status if m.data[5] == 1.0]
    assert sat and all(abs(s[3]) == 0.5 and abs(s[4]) > 0.5 for s in sat)
    assert all(abs(m.data[3]) <= 0.5 for m in c.status)
    assert any(m.data[5] == 0.0 for m in c.status)    # and not saturated where |u_raw| <= 0.5
    lvl, msg, v = wait_diagnostics(ros, diag, "/sat/controller",
                                   lambda lvl, msg, v: v.get("events.saturated") == str(len(sat)),
                                   10.0, f"events.saturated = {len(sat)}")
    assert lvl == DiagnosticStatus.OK[0]


# -- parameter fuzz through the parameter services ---------------------------------------------
_TYPES = [ParameterType.PARAMETER_BOOL, ParameterType.PARAMETER_INTEGER,
          ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_STRING,
          ParameterType.PARAMETER_BYTE_ARRAY, ParameterType.PARAMETER_BOOL_ARRAY,
          ParameterType.PARAMETER_INTEGER_ARRAY, ParameterType.PARAMETER_DOUBLE_ARRAY,
          ParameterType.PARAMETER_STRING_ARRAY, ParameterType.PARAMETER_NOT_SET]


def _random_double(rng: random.Random) -> float:
    return rng.choice([0.0, -0.0, 1.0, -1.0, 2.0, 3.0, 6.0, 1e-9, 1e-300, 1e300, -1e300,
                       NAN, INF, -INF, 1e6, 1e7, rng.uniform(-10, 10),
                       10 ** rng.uniform(-12, 12)])


_VALUE_TYPES = {"bool": ParameterType.PARAMETER_BOOL, "int": ParameterType.PARAMETER_INTEGER,
                "double": ParameterType.PARAMETER_DOUBLE,
                "string": ParameterType.PARAMETER_STRING,
                "double_array": ParameterType.PARAMETER_DOUBLE_ARRAY}


def _random_value(rng: random.Random, value_type: str | None = None) -> ParameterValue:
    """A random value; of the declared type ``value_type`` 2/3 of the time when given (so that
    pt_core's rules are reached, not only rclpy's type check).
    """
    t = (_VALUE_TYPES[value_type] if value_type is not None and rng.random() < 2 / 3
         else rng.choice(_TYPES))
    v = ParameterValue(type=t)
    if t == ParameterType.PARAMETER_BOOL:
        v.bool_value = rng.random() < 0.5
    elif t == ParameterType.PARAMETER_INTEGER:
        v.integer_value = rng.choice([0, 1, -1, 3, 4, 100, 2**31, -2**63, 2**63 - 1])
    elif t == ParameterType.PARAMETER_DOUBLE:
        v.double_value = _random_double(rng)
    elif t == ParameterType.PARAMETER_STRING:
        v.string_value = rng.choice(["", "ntv", "smc", "zero", "hold", "reliable", "events",
                                     "best_effort", "\u00e9\u00e8", "x" * 1000, "6.0", "nan"])
    elif t == ParameterType.PARAMETER_BYTE_ARRAY:
        v.byte_array_value = [bytes([rng.randrange(256)]) for _ in range(rng.randrange(4))]
    elif t == ParameterType.PARAMETER_BOOL_ARRAY:
        v.bool_array_value = [rng.random() < 0.5 for _ in range(rng.randrange(5))]
    elif t == ParameterType.PARAMETER_INTEGER_ARRAY:
        v.integer_array_value = [rng.randrange(-5, 5) for _ in range(rng.randrange(5))]
    elif t == ParameterType.PARAMETER_DOUBLE_ARRAY:
        v.double_array_value = [_random_double(rng) for _ in range(rng.choice([0, 1, 2, 3, 4,
                                                                               30]))]
    elif t == ParameterType.PARAMETER_STRING_ARRAY:
        v.string_array_value = ["a"] * rng.randrange(3)
    return v


def _random_name(rng: random.Random, names: list[str]) -> str:
    r = rng.random()
    if r < 0.75:
        return rng.choice(names)
    return rng.choice(["ntv.kk", "k", "", ".", "ntv.", "x" * 300, "use_sim_time",
                       "qos_overrides./state.publisher.depth", "ntv.k.extra", "/ntv/k",
                       "ntv..k", "\u00fc", "executor"])


def test_parameter_fuzz_never_kills_the_node_and_every_rejection_has_a_reason(ros):
    """~200 random set attempts (names, types, values incl. NaN/Inf/huge, batches of 1-3):
    every answer arrives, a rejection always carries a reason, the node stays up, and
    afterwards its control equals pt_core's law built from the parameters it reports.
    """
    rng = random.Random(20261213)
    params = CONFIG / "example1_ntv.yaml"
    control = ros.collect("control")
    pub = ros.node.create_publisher(Float64MultiArray, "state", DATA_QOS)
    proc = ros.start("pt_controller", "controller_node", params)
    client = AsyncParameterClient(ros.node, "controller")
    ros.spin_until(client.services_are_ready, 30.0, "parameter services")
    ros.wait_matched([control.sub])
    ros.spin_until(lambda: pub.get_subscription_count() > 0, 30.0, "controller input")
    names = [s.name for s in node_specs("controller", "ntv")]
    types = {s.name: s.value_type for s in node_specs("controller", "ntv")}
    attempts = accepted = 0
    reasons: Counter = Counter()
    while attempts < 200:
        batch = []
        for _ in range(rng.choice([1, 1, 1, 2, 3])):
            name = _random_name(rng, names)
            batch.append(ParameterMsg(name=name, value=_random_value(rng, types.get(name))))
        atomic = rng.random() < 0.2
        fut = (client.set_parameters_atomically if atomic else client.set_parameters)(batch)
        ros.spin_until(fut.done, 20.0, f"answer to {batch}")
        results = fut.result().results if not atomic else [fut.result().result]
        for res in results:
            attempts += 1
            if res.successful:
                accepted += 1
            else:
                reasons[res.reason.split(":")[0][:50]] += 1
                assert res.reason.strip(), f"rejection without a reason: {batch}"
        assert proc.poll() is None, ros.log(proc)[-3000:]
    print(f"\nparameter fuzz: {attempts} set attempts, {accepted} accepted; rejections by "
          f"reason: {reasons.most_common()}")
    assert 0 < accepted < attempts
    # the node still computes the law of the parameters it now holds
    fut = client.get_parameters(names)
    ros.spin_until(fut.done, 20.0, "the parameters")
    current = {n: Parameter.from_parameter_msg(ParameterMsg(name=n, value=v)).value
               for n, v in zip(names, fut.result().values)}
    current = {n: (list(v) if isinstance(v, (list, tuple)) or hasattr(v, "tolist") else v)
               for n, v in current.items()}
    law = build_controller(resolve_params("controller", current))
    # an accepted reference.setpoint began a segment at the next sample (issue 11): the law
    # then depends on when; ~/reset starts the reference over from the parameters held
    ros.call_trigger("/controller/reset")
    for i, t in enumerate((0.5, 1.0, 1.5)):
        x = [-1.0 + 0.1 * i, 0.2, 0.3]
        n = len(control)
        pub.publish(make_array(100.0 + t, x, STATE))   # later than any time used above
        ros.spin_until(lambda: len(control) > n, 20.0, f"control for t = {100.0 + t}")
        out = law.compute(100.0 + t, x)
        assert control[-1].data[1] == (out.u if math.isfinite(out.u) else 0.0)
    assert proc.poll() is None


def test_observer_never_publishes_a_non_finite_estimate(ros):
    """An observer without guard (freeze_before = 0) whose step just before T meets a huge
    (finite) output overflows: the node keeps its last finite estimate, publishes nothing
    for that sample, reports ERROR on /diagnostics, and recovers at the next episode.
    """
    params = derived_params(CONFIG / "example2_output_feedback.yaml", ros.tmp / "obs.yaml",
                            observer={"T": 2.0, "guard.freeze_before": 0.0})
    diag = ros.collect("/diagnostics", DiagnosticArray)
    estimate = ros.collect("state_estimate")
    proc = ros.start("pt_observer", "observer_node", params)
    out = _injector(ros, "output", 1)
    ctl = _injector(ros, "control", 1)                 # observer
    ros.wait_matched([estimate.sub])
    spin_for(ros, 1.0)

    def estimates_at(t):
        return [m for m in estimate if m.data[0] == t]

    out.publish(make_array(0.0, [0.0], ["t", "y"]))
    ros.spin_until(lambda: estimates_at(0.0), 20.0, "the estimate at t = 0")
    ctl.publish(make_array(0.0, [0.0], ["t", "u"]))
    out.publish(make_array(0.001, [0.0], ["t", "y"]))
    ros.spin_until(lambda: estimates_at(0.001), 20.0, "the estimate at t = 0.001")
    ctl.publish(make_array(0.001, [0.0], ["t", "u"]))
    out.publish(make_array(2.0 - 1e-12, [1e290], ["t", "y"]))   # the step to T - 1e-12
    lvl, msg, v = wait_diagnostics(ros, diag, "/observer",
                                   lambda lvl, msg, v: lvl == DiagnosticStatus.ERROR[0],
                                   10.0, "the observer to report ERROR")
    assert "not finite" in msg and int(v["events.estimate_not_finite"]) == 1
    assert not estimates_at(2.0 - 1e-12)
    out.publish(make_array(0.0, [0.5], ["t", "y"]))             # a new episode
    n = len(estimate)
    ros.spin_until(lambda: len(estimate) > n, 20.0, "the estimate of the new episode")
    assert list(estimate[-1].data) == [0.0, 0.0, 0.0]           # xhat0 again
    wait_diagnostics(ros, diag, "/observer", lambda lvl, msg, v: lvl == DiagnosticStatus.OK[0]
                     and "events.new_episode" in v, 10.0, "the observer back to OK")
    assert all(math.isfinite(x) for m in estimate for x in m.data)
    assert proc.poll() is None

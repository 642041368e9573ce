"""The plant takes plans (``control_plan``) in real time: each sample gets its own entry.

The probe plays the controller of a real-time plant process (Example 1, 100 Hz) and reads
what the plant says it applied (``applied_control``): a plan's entry j acts from the sample
j periods after the plan's own; after the last entry that one is held; a control from a
later sample gives its own next sample and leaves an older plan the samples it still covers;
a plan older than the one held is never applied, nor one from a sample the plant has not
published (counted); malformed
plans are dropped by cause; the plant lives through all of it.  A real controller's
``deactivate`` stops a plant that holds its plan.
"""

from __future__ import annotations

from collections import Counter

from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from std_msgs.msg import Float64MultiArray

from pt_ros_common.messages import field_labels, make_array
from pt_ros_common.qos import DATA_QOS
from pt_ros_common.testing import derived_params, samples_by_time
from ros_harness import CONFIG, alive, raw_array, spin_for, wait_diagnostics

RATE = 100.0
STEPS = 30


def _plan(t: float, controls) -> Float64MultiArray:
    return make_array(t, list(controls), field_labels("u", len(controls)))


def test_the_plant_applies_each_samples_entry_of_the_newest_plan(ros):
    params = derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "plan.yaml",
                            **{"/**": {"lockstep": False, "rate_hz": RATE}},
                            plant={"duration": 60.0, "autostart": False,
                                   "control_timeout": 0.0})
    applied = ros.collect("applied_control")
    state = ros.collect("state")
    diag = ros.collect("/diagnostics", DiagnosticArray)
    plant = ros.start("pt_plant_sim", "plant_node", params)
    pub_control = ros.node.create_publisher(Float64MultiArray, "control", DATA_QOS)
    pub_plan = ros.node.create_publisher(Float64MultiArray, "control_plan", DATA_QOS)
    ros.spin_until(lambda: pub_plan.get_subscription_count() > 0
                   and pub_control.get_subscription_count() > 0, 30.0, "the plant")
    ros.wait_matched([applied.sub, state.sub, diag.sub])
    ros.call_trigger("/plant/reset")
    ros.spin_until(lambda: len(state) > 5, 30.0, "the plant's first samples")

    def newest() -> float:
        return state[-1].data[0]

    def reports_from(t0: float) -> dict[int, float]:
        ta, ua = samples_by_time(applied)
        return {round(t * RATE): float(u) for t, u in zip(ta, ua[:, 0]) if t >= t0}

    # a plan from the newest sample: entry j = 1000 + j for the sample j periods later
    t_s = newest()
    k_s = round(t_s * RATE)
    pub_plan.publish(_plan(t_s, [1000.0 + j for j in range(1, STEPS + 1)]))
    ros.spin_until(lambda: max(reports_from(t_s), default=0) > k_s + STEPS + 10, 30.0,
                   "the reports of the plan's samples and after")
    got = {k: u for k, u in reports_from(t_s).items() if u >= 1000.0}
    assert len(got) >= STEPS // 2, got              # a loaded probe may miss some reports
    for k, u in got.items():
        assert u == 1000.0 + min(k - k_s, STEPS), (k, u)   # its own entry, then the last
    assert max(got) - k_s > STEPS                   # the last entry held after the plan

    # a plan from two periods back (entries 2000 + j) and a control of the newest sample
    # (-5): the control gives its own next sample, the older plan the samples it still
    # covers, the control the ones after; a plan older than the one held is never applied
    t_a = newest()
    k_p = round(t_a * RATE) - 2
    pub_plan.publish(_plan(k_p / RATE, [2000.0 + j for j in range(1, STEPS + 1)]))
    pub_control.publish(make_array(t_a, [-5.0], ["t", "u"]))
    spin_for(ros, 0.2)
    pub_plan.publish(_plan((k_p - 1) / RATE, [4000.0] * STEPS))
    ros.spin_until(lambda: max(reports_from(t_a), default=0) > k_p + STEPS + 10, 30.0,
                   "the reports of the plan's samples and after")
    mixed = {k: u for k, u in reports_from(t_a).items() if u == -5.0 or u >= 2000.0}
    for k, u in mixed.items():
        if u != -5.0:
            assert u == 2000.0 + (k - k_p) and k - k_p <= STEPS, (k, u)
        elif k - k_p <= STEPS:
            assert k == k_p + 3, (k, u)     # inside the plan: only the control's own sample
    assert sum(u >= 2000.0 for u in mixed.values()) >= STEPS // 2, mixed
    t_old = min(k for k, u in mixed.items() if k - k_p > STEPS) / RATE   # the control alone
    # from a sample the plant has not published (another episode's): never applied
    pub_plan.publish(_plan(t_old + 100.0, [3000.0] * STEPS))
    spin_for(ros, 0.2)
    bad = Counter()
    for msg, cause in ((raw_array("t,u1,u2", [t_old, 7777.0, 7777.0, 7777.0]), "labels"),
                       (raw_array("t,x1", [t_old, 7777.0]), "labels"),
                       (raw_array(None, [t_old, 7777.0]), "labels"),
                       (_plan(t_old, [7777.0, float("nan")]), "non_finite"),
                       (raw_array("t", [t_old]), "labels")):       # no entry at all
        pub_plan.publish(msg)
        bad[f"control_plan:{cause}"] += 1
        spin_for(ros, 0.2)   # in real time an input keeps the newest only: one at a time
    spin_for(ros, 1.0)
    after = reports_from(t_old)
    assert len(after) > 10 and set(after.values()) == {-5.0}, set(after.values())

    def counted(lvl, msg, v) -> bool:
        dropped = {k[len("dropped."):]: int(n) for k, n in v.items()
                   if k.startswith("dropped.control_plan")}
        return dropped == dict(bad) and \
            int(v.get("events.control_for_unpublished_sample", 0)) >= 1
    wait_diagnostics(ros, diag, "/plant", counted, 10.0,
                     f"the plant to count {dict(bad)} and the plan from the future")
    assert alive(ros) == ["plant_node"] and plant.poll() is None


def test_a_deactivated_controller_stops_a_plant_that_holds_its_plan(ros):
    """``deactivate`` sends u = 0 as a control and as a plan with the last input's stamp: a
    plant holding a plan of that sample (which a plain control of the same sample does not
    replace) applies 0 from then on, as without plans.
    """
    params = derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "plan.yaml",
                            **{"/**": {"lockstep": False, "rate_hz": RATE}},
                            plant={"duration": 60.0, "autostart": False,
                                   "control_timeout": 0.0},
                            controller={"input_timeout": 0.0})
    applied, plans = ros.collect("applied_control"), ros.collect("control_plan")
    ros.start("pt_controller", "controller_node", params)
    ros.start("pt_plant_sim", "plant_node", params)
    ros.wait_matched([applied.sub, plans.sub])
    ros.call_trigger("/plant/reset")
    ros.spin_until(lambda: len(plans) > 20 and len(applied) > 20, 30.0, "plans applied")
    ros.transition("/controller", Transition.TRANSITION_DEACTIVATE)
    n = len(applied)
    ros.spin_until(lambda: len(applied) > n + 20, 20.0, "the plant's reports after it")
    tail = [m.data[1] for m in list(applied)[-10:]]
    assert tail == [0.0] * 10, tail
    assert plans[-1].data[1:].tolist() == [0.0] * 20     # the plan of deactivate

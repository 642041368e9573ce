"""Parameters through rclpy's parameter services (what ``ros2 param set/get/describe`` call)."""

from __future__ import annotations

import subprocess

import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import Float64MultiArray

from pt_core.ntv import NTVStateFeedback
from pt_ros_common.messages import make_array
from pt_ros_common.qos import DATA_QOS
from pt_ros_common.testing import derived_params
from ros_harness import CONFIG

X = [-1.0, 0.0, 1.0]


class _ControllerUnderTest:
    """A controller_node process fed state samples by the test."""

    def __init__(self, ros) -> None:
        self.ros = ros
        self.control = ros.collect("control")
        self.pub = ros.node.create_publisher(Float64MultiArray, "state", DATA_QOS)
        self.proc = ros.start("pt_controller", "controller_node", CONFIG / "example1_ntv.yaml")
        self.client = AsyncParameterClient(ros.node, "controller")
        ros.spin_until(lambda: self.client.services_are_ready(), 30.0, "parameter services")
        ros.wait_matched([self.control.sub])
        ros.spin_until(lambda: self.pub.get_subscription_count() > 0, 30.0, "controller input")

    def u_at(self, t: float) -> float:
        n = len(self.control)
        self.pub.publish(make_array(t, X, ["t", "x1", "x2", "x3"]))
        self.ros.spin_until(lambda: len(self.control) > n and self.control[-1].data[0] == t,
                            20.0, f"control for t = {t}")
        return self.control[-1].data[1]

    def _wait(self, fut):
        self.ros.spin_until(fut.done, 20.0, "parameter service answer")
        return fut.result()

    def set(self, name: str, value):
        return self._wait(self.client.set_parameters([Parameter(name, value=value)])).results[0]

    def get(self, name: str):
        return self._wait(self.client.get_parameters([name])).values[0]

    def describe(self, name: str):
        return self._wait(self.client.describe_parameters([name])).descriptors[0]


def _law(k: float) -> NTVStateFeedback:
    return NTVStateFeedback(3, [0.0] * 3, k, 1.0, 1.0, r=1, tp=6.0, freeze_before=0.01)


def test_live_gain_change_changes_next_control(ros):
    c = _ControllerUnderTest(ros)
    u1 = c.u_at(1.0)
    assert u1 == _law(6.0).compute(1.0, X).u
    res = c.set("ntv.k", 8.0)
    assert res.successful, res.reason
    assert c.get("ntv.k").double_value == 8.0
    u2 = c.u_at(1.001)
    assert u2 == _law(8.0).compute(1.001, X).u
    assert u2 != _law(6.0).compute(1.001, X).u


@pytest.mark.parametrize("name,value,words", [
    ("ntv.k", 2.0, ["ntv.k", "> order n = 3"]),            # Theorem 1 needs k > n
    ("ntv.h_b", 2.0, ["ntv.h_b", "<= ntv.h_a"]),           # Property 1 needs b <= a
    ("ntv.k", -1.0, ["ntv.k"]),                            # descriptor range
    ("guard.freeze_before", 7.0, ["guard.freeze_before", "< tp"]),
    ("tp", 0.0, ["tp", "> 0"]),
])
def test_rule_breaking_value_rejected_with_reason_old_value_kept(ros, name, value, words):
    c = _ControllerUnderTest(ros)
    before = c.get(name).double_value
    res = c.set(name, value)
    assert not res.successful
    for w in words:
        assert w in res.reason, res.reason
    assert c.get(name).double_value == before
    assert c.u_at(1.0) == _law(6.0).compute(1.0, X).u      # law unchanged, node alive


def test_read_only_and_wrong_type_rejected(ros):
    c = _ControllerUnderTest(ros)
    res = c.set("order", 4)
    assert not res.successful and "read-only" in res.reason
    res = c.set("ntv.k", "fast")
    assert not res.successful and "type" in res.reason.lower()
    assert c.get("order").integer_value == 3
    d = c.describe("ntv.k")
    assert d.type == ParameterType.PARAMETER_DOUBLE and d.description
    # k > 0 is an open bound: a ROS range [0, 1e6] would claim 0 is allowed
    assert not d.floating_point_range and d.additional_constraints == "must be > 0 and <= 1e+06"
    d = c.describe("guard.freeze_before")
    assert d.floating_point_range[0].from_value == 0.0 and d.floating_point_range[0].to_value == 1e9
    assert c.describe("order").read_only


@pytest.mark.parametrize("change,words", [
    ({"ntv.k": 6}, ["ntv.k"]),                             # integer for a double
    ({"ntv.h_a": 0.5, "ntv.h_b": 1.0}, ["ntv.h_b"]),       # b > a
    ({"ntv.kk": 6.0}, ["unknown", "ntv.kk"]),              # typo
    ({"ntv.k": 2.0}, ["ntv.k", "> order"]),                # k <= n
])
def test_bad_parameter_file_exits_nonzero_with_message(ros, change, words):
    params = derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "bad.yaml",
                            controller=change)
    p = ros.start("pt_controller", "controller_node", params)
    try:
        rc = p.wait(30)
    except subprocess.TimeoutExpired:
        pytest.fail("controller_node kept running with a bad parameter file")
    out = ros.log(p)
    assert rc != 0
    for w in words:
        assert w in out, out


def test_rclpy_own_parameters_in_the_file_are_accepted(ros):
    """A file may set the parameters rclpy declares itself (pt_core.params.is_ros_own): the
    node starts, as pt-sim reading the same file does, and rclpy applies them.
    """
    from pt_core.config import ClosedLoopConfig
    params = derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "ros_own.yaml",
                            controller={"use_sim_time": False,
                                        "start_type_description_service": False,
                                        "qos_overrides./control.publisher.depth": 10})
    assert ClosedLoopConfig.from_file(str(params)).controller["ntv.k"] == 6.0
    proc = ros.start("pt_controller", "controller_node", params)
    client = AsyncParameterClient(ros.node, "controller")
    ros.spin_until(lambda: client.services_are_ready(), 30.0, "parameter services")
    fut = client.get_parameters(["start_type_description_service"])
    ros.spin_until(fut.done, 20.0, "parameter service answer")
    assert fut.result().values[0].bool_value is False
    assert proc.poll() is None


def test_sched_priority_puts_every_thread_of_the_node_under_fifo(ros):
    """``sched_priority: 10`` moves all threads of the process (DDS ones included) to
    SCHED_FIFO; where the kernel refuses, the node warns, keeps running and changes nothing.
    """
    import os
    params = derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "fifo.yaml",
                            **{"/**": {"sched_priority": 10}})
    proc = ros.start("pt_controller", "controller_node", params)
    client = AsyncParameterClient(ros.node, "controller")
    ros.spin_until(lambda: client.services_are_ready(), 30.0, "parameter services")
    ros.spin_until(lambda: "thread(s)" in ros.log(proc), 10.0, "the scheduling log line")
    tids = [int(t) for t in os.listdir(f"/proc/{proc.pid}/task")]
    policies = {os.sched_getscheduler(t) for t in tids}
    if "SCHED_FIFO priority 10 on" in ros.log(proc):
        assert len(tids) > 3 and policies == {os.SCHED_FIFO}
        assert {os.sched_getparam(t).sched_priority for t in tids} == {10}
    else:
        assert "refused" in ros.log(proc) and os.SCHED_FIFO not in policies
    assert proc.poll() is None

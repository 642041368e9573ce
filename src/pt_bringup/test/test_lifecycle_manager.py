"""The lifecycle manager: its parameters refused with their rule (exit 1), and
:func:`bring_up` configuring and activating a real lifecycle node in order, or naming the
node whose service is not offered.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from pt_bringup.lifecycle_manager import SPECS, Refused, bring_up
from pt_ros_common.domain import reserve_domain


class _Managed(LifecycleNode):
    """A lifecycle node that notes its transitions."""

    def __init__(self, name: str, context) -> None:
        super().__init__(name, context=context)
        self.seen: list[str] = []

    def on_configure(self, state):
        self.seen.append("configure")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        self.seen.append("activate")
        return super().on_activate(state)


@pytest.fixture
def graph():
    with reserve_domain() as res:
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=res.domain)
        executor = SingleThreadedExecutor(context=ctx)
        manager = rclpy.create_node("lifecycle_manager", context=ctx)
        executor.add_node(manager)
        try:
            yield ctx, executor, manager
        finally:
            manager.destroy_node()
            executor.shutdown()
            rclpy.try_shutdown(context=ctx)


def test_bring_up_configures_then_activates_in_order(graph):
    ctx, executor, manager = graph
    a, b = _Managed("managed_a", ctx), _Managed("managed_b", ctx)
    try:
        for node in (a, b):
            executor.add_node(node)
        bring_up(manager, executor, ["managed_a", "managed_b"], ["managed_b"], 20.0)
        assert a.seen == ["configure"] and b.seen == ["configure", "activate"]
        assert not list(manager.clients)   # its clients are gone
    finally:
        a.destroy_node()
        b.destroy_node()


def test_bring_up_names_a_node_that_is_not_there(graph):
    _, executor, manager = graph
    with pytest.raises(Refused, match=r"nobody/change_state not offered within 0.5 s"):
        bring_up(manager, executor, ["nobody"], [], 0.5)


def test_a_bad_parameter_exits_1_with_its_rule():
    assert {s.name for s in SPECS} == {"configure", "activate", "timeout", "linger"}
    with reserve_domain() as res:
        proc = subprocess.run(
            [sys.executable, "-m", "pt_bringup.lifecycle_manager", "--ros-args",
             "-p", "timeout:=-1.0", "-p", "configure:=[x]"],
            capture_output=True, text=True, timeout=60,
            env={**os.environ, "ROS_DOMAIN_ID": str(res.domain),
                 "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    assert proc.returncode == 1, proc.stderr
    assert "lifecycle_manager: error: lifecycle_manager: invalid parameter(s): " \
        "lifecycle_manager.timeout: must lie in [0, 86400], got -1.0" in proc.stderr, proc.stderr

"""A managed node's working timer lives only while the node is active: deactivate destroys
it, activate makes one again, never a second (pt_ros_common.lifecycle.ManagedNode.active_timer).

The controller runs in real time with ``trigger: timer``, so each tick of its timer publishes
one control on the latest input; the probe plays the plant with a single sample.  A timer left
behind by ``deactivate`` would tick twice as often after ``activate``.  Under load a timer can
only fall behind (rclpy fires a late timer once), so the upper bound on the count is safe.
"""

from __future__ import annotations

from lifecycle_msgs.msg import Transition
from std_msgs.msg import Float64MultiArray

from pt_ros_common.messages import make_array
from pt_ros_common.qos import DATA_QOS
from pt_ros_common.testing import derived_params
from ros_harness import CONFIG, spin_for

RATE_HZ = 50.0


def _controls_in(ros, control, seconds: float) -> int:
    before = len(control)
    spin_for(ros, seconds)
    return len(control) - before


def test_deactivate_stops_the_timer_and_activate_makes_exactly_one(ros):
    params = derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "rt.yaml",
                            **{"/**": {"lockstep": False, "rate_hz": RATE_HZ}},
                            controller={"trigger": "timer", "input_timeout": 0.0,
                                        "latency.compensation": "none"})
    control = ros.collect("control")
    ros.start("pt_controller", "controller_node", params)
    pub = ros.node.create_publisher(Float64MultiArray, "state", DATA_QOS)
    ros.spin_until(lambda: pub.get_subscription_count() > 0
                   and control.sub.get_publisher_count() > 0, 30.0, "the controller")
    spin_for(ros, 1.0)
    pub.publish(make_array(0.0, [-1.0, 0.0, 1.0], ["t", "x1", "x2", "x3"]))
    ros.spin_until(lambda: len(control) > 0, 20.0, "the first control")
    window = 2.0
    # one timer: measured 100 per window (load 3); a timer left behind doubles it (200)
    limit = 1.3 * RATE_HZ * window
    assert 0 < _controls_in(ros, control, window) <= limit
    for cycle in range(2):
        ros.transition("/controller", Transition.TRANSITION_DEACTIVATE)
        spin_for(ros, 0.3)                  # the u = 0 of deactivate arrives
        assert control[-1].data[1] == 0.0
        assert _controls_in(ros, control, 0.5) == 0, "controls while inactive"
        ros.transition("/controller", Transition.TRANSITION_ACTIVATE)
        n = _controls_in(ros, control, window)
        print(f"cycle {cycle}: {n} controls in {window} s")
        assert 0 < n <= limit, f"cycle {cycle}: {n} controls in {window} s at {RATE_HZ} Hz"

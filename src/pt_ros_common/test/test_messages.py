"""The wire convention: round trip and every malformation cause."""

import math

import pytest
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from pt_ros_common.messages import MalformedMessage, field_labels, make_array, parse_array


def test_round_trip_and_layout():
    labels = field_labels("x", 3)
    assert labels == ["t", "x1", "x2", "x3"]
    msg = make_array(0.25, [1.0, -2.0, 3.5], labels)
    dim = msg.layout.dim[0]
    assert dim.label == "t,x1,x2,x3" and dim.size == 4 and dim.stride == 4
    assert parse_array(msg, labels) == (0.25, [1.0, -2.0, 3.5])


@pytest.mark.parametrize("mutate,cause", [
    (lambda m: setattr(m, "data", [0.0, 1.0, 2.0]), "length"),
    (lambda m: setattr(m, "data", [0.0, 1.0, math.nan, 2.0]), "non_finite"),
    (lambda m: setattr(m, "data", [0.0, 1.0, math.inf, 2.0]), "non_finite"),
    (lambda m: setattr(m.layout, "dim", []), "labels"),
    (lambda m: setattr(m.layout, "dim", [MultiArrayDimension(label="t,a,b,c", size=4,
                                                             stride=4)]), "labels"),
])
def test_malformed_messages_name_their_cause(mutate, cause):
    labels = field_labels("x", 3)
    msg = make_array(0.0, [1.0, 2.0, 3.0], labels)
    mutate(msg)
    with pytest.raises(MalformedMessage) as exc:
        parse_array(msg, labels)
    assert exc.value.cause == cause


def test_make_array_rejects_label_mismatch():
    with pytest.raises(ValueError):
        make_array(0.0, [1.0], ["t", "x1", "x2"])
    assert isinstance(make_array(0.0, [], ["t"]), Float64MultiArray)


def test_array_publisher_builds_the_convention_and_skips_unwatched_topics():
    """ArrayPublisher's message equals make_array's; nothing is built while nobody listens."""
    import rclpy
    from rclpy.qos import QoSProfile

    from pt_ros_common.messages import ArrayPublisher

    from pt_ros_common.domain import reserve_domain

    res = reserve_domain()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=res.domain)
    try:
        node = rclpy.create_node("array_publisher_test", context=ctx)
        labels = field_labels("x", 2)
        pub = ArrayPublisher(node, "arrays", labels, QoSProfile(depth=10))
        assert not pub.has_subscribers() and pub.publish(0.5, [1.0, 2.0]) is False
        got = []
        node.create_subscription(Float64MultiArray, "arrays", got.append, QoSProfile(depth=10))
        assert pub.has_subscribers()   # same participant: matched at once
        assert pub.publish(0.5, [1.0, -2.0]) is True
        with pytest.raises(ValueError, match="labels"):
            pub.publish(0.6, [1.0])
        ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        for _ in range(50):
            if got:
                break
            ex.spin_once(timeout_sec=0.1)
        assert len(got) == 1
        assert got[0] == make_array(0.5, [1.0, -2.0], labels)
        assert parse_array(got[0], labels) == (0.5, [1.0, -2.0])
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
        res.release()

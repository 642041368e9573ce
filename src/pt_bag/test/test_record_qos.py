"""The recorder's QoS rule (``record_node.adapt_request_qos``) over mixed publishers.

rosbag2's rule (``adapt_request_to_offers``): a subscription is reliable only if *all*
publishers offer reliable, transient local only if *all* offer it -- a reliable reader
matches no best-effort writer, a transient-local reader no volatile one, so one such
publisher must turn the request down or its messages are lost. The rule's tests need no
ROS graph: the publisher profiles are real ``rclpy.qos.QoSProfile`` objects, as
``get_publishers_info_by_topic`` reports them; the last test runs the recorder over DDS.
"""

from __future__ import annotations

import pytest
import rclpy
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from pt_bag.record_node import QUEUE_DEPTH, RecordNode, adapt_request_qos
from pt_ros_common.domain import reserve_domain
from pt_ros_common.qos import STATUS_QOS, data_qos

R, B = ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT
TL, V = DurabilityPolicy.TRANSIENT_LOCAL, DurabilityPolicy.VOLATILE


def offered(reliability: ReliabilityPolicy, durability: DurabilityPolicy) -> QoSProfile:
    """A publisher's profile as discovery reports it (history unknown, depth 0)."""
    return QoSProfile(history=HistoryPolicy.UNKNOWN, depth=0, reliability=reliability,
                      durability=durability)


@pytest.mark.parametrize("publishers, reliability, durability", [
    pytest.param([(R, V)], R, V, id="one reliable"),
    pytest.param([(R, V), (R, V), (R, V)], R, V, id="all reliable"),
    pytest.param([(R, V), (B, V), (R, V)], B, V, id="one best-effort among reliable"),
    pytest.param([(B, V), (B, V)], B, V, id="all best-effort"),
    pytest.param([(R, TL), (R, TL)], R, TL, id="all transient-local"),
    pytest.param([(R, TL), (R, V)], R, V, id="mixed durability"),
    pytest.param([(R, TL), (B, TL)], B, TL, id="transient-local, mixed reliability"),
    pytest.param([(B, TL), (R, V)], B, V, id="both mixed"),
    pytest.param([], B, V, id="no publishers"),
])
def test_request_is_the_weakest_offer(publishers, reliability, durability) -> None:
    # a generator, as the recorder passes it
    qos = adapt_request_qos(offered(r, d) for r, d in publishers)
    assert (qos.reliability, qos.durability) == (reliability, durability)
    assert qos.history == HistoryPolicy.KEEP_LAST and qos.depth == QUEUE_DEPTH


def test_depth_is_the_callers() -> None:
    qos = adapt_request_qos([offered(R, V)], depth=7)
    assert (qos.history, qos.depth) == (HistoryPolicy.KEEP_LAST, 7)


def test_the_recorder_keeps_all() -> None:
    """The recorder's request: keep-all, so a callback that falls behind loses nothing."""
    qos = adapt_request_qos([offered(R, V), offered(R, V)], keep_all=True)
    assert qos.history == HistoryPolicy.KEEP_ALL
    assert (qos.reliability, qos.durability) == (R, V)


def test_the_running_recorder_requests_reliable_keep_all_of_the_loops_topics(tmp_path) -> None:
    """The recorder over DDS, against publishers with the loop's own QoS: what it requests
    on the wire (the graph's view of its subscriptions, seen by another node) is reliable and
    volatile like every offer, and its subscriptions keep all (its /diagnostics report).  A
    best-effort or keep-last recording loses controls only under load: this fails every time.
    """
    topics = {"/state": data_qos("reliable"), "/control": data_qos("reliable"),
              "/plant/status": STATUS_QOS}
    with reserve_domain() as res:
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=res.domain)
        try:
            loop = rclpy.create_node("loop", context=ctx)
            probe = rclpy.create_node("probe", context=ctx)
            for name, qos in topics.items():
                loop.create_publisher(Float64MultiArray, name, qos)
            rec = RecordNode(list(topics), str(tmp_path / "bag"), context=ctx)
            assert rec.trigger_configure() == TransitionCallbackReturn.SUCCESS
            assert rec.trigger_activate() == TransitionCallbackReturn.SUCCESS
            assert sorted(rec._subs) == sorted(topics)
            report = dict(rec._diag_values())
            for name in topics:
                offers = probe.get_publishers_info_by_topic(name)
                assert [o.qos_profile.reliability for o in offers] == [R]
                requests = [i.qos_profile for i in probe.get_subscriptions_info_by_topic(name)
                            if i.node_name == "record_node"]
                assert [(q.reliability, q.durability) for q in requests] == [(R, V)], name
                assert report[f"qos.{name}"] == "reliable, keep_all, volatile"
            rec.trigger_shutdown()
            for node in (rec, loop, probe):
                node.destroy_node()
        finally:
            rclpy.try_shutdown(context=ctx)

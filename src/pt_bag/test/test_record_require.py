"""record_node's ``require_topics`` (in-process): activation waits for a publisher of each,
and fails naming the missing ones; a required topic it would not record is refused at
configure.
"""

import rclpy
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from pt_bag.record_node import RecordNode
from pt_ros_common.domain import reserve_domain
from pt_ros_common.qos import DATA_QOS

SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE


def _recorder(ctx, out, **params) -> RecordNode:
    return RecordNode(["/a", "/b"], str(out), context=ctx,
                      parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])


def test_activation_waits_for_the_required_topics_and_names_a_missing_one(tmp_path):
    with reserve_domain() as res:
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=res.domain)
        try:
            rec = _recorder(ctx, tmp_path / "bag0", require_topics=["/c"])
            assert rec.trigger_configure() == FAILURE
            assert "require_topics ['/c'] are not among the topics" in rec.configure_error
            assert not (tmp_path / "bag0").exists()
            rec.destroy_node()

            rec = _recorder(ctx, tmp_path / "bag1", require_topics=["/a"], match_timeout=0.5)
            assert rec.trigger_configure() == SUCCESS
            assert rec.trigger_activate() == FAILURE, "activated without a publisher of /a"
            assert "no publisher of the required topics ['/a'] after 0.5 s" in \
                rec.configure_error
            other = rclpy.create_node("publisher", context=ctx)
            other.create_publisher(Float64MultiArray, "/a", DATA_QOS)
            assert rec.set_parameters([Parameter("match_timeout", value=10.0)])[0].successful
            assert rec.trigger_activate() == SUCCESS
            assert list(rec._subs) == ["/a"]      # /b has no publisher and is not required
            rec.trigger_shutdown()
            rec.destroy_node()
            other.destroy_node()
        finally:
            rclpy.try_shutdown(context=ctx)

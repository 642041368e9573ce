"""bridge_node starts with the defaults of pt_core's specs and offers its interface (in-process)."""

from pt_ros2_control_bridge.bridge_node import BridgeNode
from pt_ros_common.testing import check_node_interface


def test_node_interface():
    check_node_interface(BridgeNode, "ros2_control_bridge", ("-p", "order:=2"))

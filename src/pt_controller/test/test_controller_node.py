"""controller_node declares pt_core's specs and offers its interface in every lifecycle state."""

from pt_controller.controller_node import ControllerNode
from pt_ros_common.testing import check_node_interface


def test_node_interface():
    check_node_interface(ControllerNode, "controller")

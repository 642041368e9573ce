"""observer_node declares pt_core's specs and offers its interface in every lifecycle state."""

from pt_observer.observer_node import ObserverNode
from pt_ros_common.testing import check_node_interface


def test_node_interface():
    check_node_interface(ObserverNode, "observer")

"""observer_node starts with the defaults of pt_core's specs and offers its interface (in-process)."""

import os

import rclpy

from pt_core.params import NODE_SPECS
from pt_observer.observer_node import ObserverNode

# private domain (in-process nodes still join DDS): 200..229 by process
_DOMAIN = 200 + os.getpid() % 30


def test_node_interface():
    rclpy.init(args=["observer_node", "--ros-args", "-p", "autostart:=false"] if "observer" == "plant"
               else ["observer_node"], domain_id=_DOMAIN)
    try:
        node = ObserverNode()
        try:
            names = {n for n, _ in node.get_service_names_and_types_by_node("observer", "/")}
            assert "/observer/reset" in names
            assert "/observer/set_parameters" in names
            declared = set(node._parameters)
            assert {s.name for s in NODE_SPECS["observer"]} <= declared
            pubs = {t for t, _ in node.get_publisher_names_and_types_by_node("observer", "/")}
            assert "/observer/status" in pubs and "/diagnostics" in pubs
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown()

"""controller_node starts with the defaults of pt_core's specs and offers its interface (in-process)."""

import os

import rclpy

from pt_core.params import NODE_SPECS
from pt_controller.controller_node import ControllerNode

# private domain (in-process nodes still join DDS): 200..229 by process
_DOMAIN = 200 + os.getpid() % 30


def test_node_interface():
    rclpy.init(args=["controller_node", "--ros-args", "-p", "autostart:=false"] if "controller" == "plant"
               else ["controller_node"], domain_id=_DOMAIN)
    try:
        node = ControllerNode()
        try:
            names = {n for n, _ in node.get_service_names_and_types_by_node("controller", "/")}
            assert "/controller/reset" in names
            assert "/controller/set_parameters" in names
            declared = set(node._parameters)
            assert {s.name for s in NODE_SPECS["controller"]} <= declared
            pubs = {t for t, _ in node.get_publisher_names_and_types_by_node("controller", "/")}
            assert "/controller/status" in pubs and "/diagnostics" in pubs
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown()

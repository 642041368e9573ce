"""plant_node starts with the defaults of pt_core's specs and offers its interface (in-process)."""

import os

import rclpy

from pt_core.params import NODE_SPECS
from pt_plant_sim.plant_node import PlantNode

# private domain (in-process nodes still join DDS): 200..229 by process
_DOMAIN = 200 + os.getpid() % 30


def test_node_interface():
    rclpy.init(args=["plant_node", "--ros-args", "-p", "autostart:=false"] if "plant" == "plant"
               else ["plant_node"], domain_id=_DOMAIN)
    try:
        node = PlantNode()
        try:
            names = {n for n, _ in node.get_service_names_and_types_by_node("plant", "/")}
            assert "/plant/reset" in names
            assert "/plant/set_parameters" in names
            declared = set(node._parameters)
            assert {s.name for s in NODE_SPECS["plant"]} <= declared
            pubs = {t for t, _ in node.get_publisher_names_and_types_by_node("plant", "/")}
            assert "/plant/status" in pubs and "/diagnostics" in pubs
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown()

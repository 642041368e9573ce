"""Checks shared by the node packages' own tests."""

from __future__ import annotations

import os

import rclpy

from pt_core.params import NODE_SPECS

__all__ = ["check_node_interface"]


def check_node_interface(node_class, kind: str, ros_args: tuple[str, ...] = ()) -> None:
    """Start ``node_class`` in-process and check the interface every pt_control node offers.

    ``~/reset`` and the parameter services, every parameter of pt_core's spec for
    ``kind``, ``~/status`` and ``/diagnostics``.  The node joins a private DDS domain
    (200..229 by process id).
    """
    args = [kind] + (["--ros-args", *ros_args] if ros_args else [])
    rclpy.init(args=args, domain_id=200 + os.getpid() % 30)
    try:
        node = node_class()
        try:
            services = {n for n, _ in node.get_service_names_and_types_by_node(kind, "/")}
            assert f"/{kind}/reset" in services and f"/{kind}/set_parameters" in services
            assert {s.name for s in NODE_SPECS[kind]} <= set(node._parameters)
            pubs = {t for t, _ in node.get_publisher_names_and_types_by_node(kind, "/")}
            assert f"/{kind}/status" in pubs and "/diagnostics" in pubs
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown()

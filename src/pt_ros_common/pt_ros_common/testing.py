"""Checks shared by the node packages' own tests."""

from __future__ import annotations

import rclpy

from pt_core.nodes import node_specs

from .domain import reserve_domain

__all__ = ["check_node_interface"]


def check_node_interface(node_class, kind: str, ros_args: tuple[str, ...] = ()) -> None:
    """Start ``node_class`` in-process and check the interface every pt_control node offers.

    ``~/reset`` and the parameter services, every parameter of pt_core's spec for
    ``kind``, ``~/status`` and ``/diagnostics``.  The node joins a DDS domain reserved for
    the check (:func:`pt_ros_common.domain.reserve_domain`).
    """
    args = [kind] + (["--ros-args", *ros_args] if ros_args else [])
    res = reserve_domain()
    rclpy.init(args=args, domain_id=res.domain)
    try:
        node = node_class()
        try:
            services = {n for n, _ in node.get_service_names_and_types_by_node(kind, "/")}
            assert f"/{kind}/reset" in services and f"/{kind}/set_parameters" in services
            assert {s.name for s in node_specs(kind)} <= set(node.list_parameters([], 0).names)
            pubs = {t for t, _ in node.get_publisher_names_and_types_by_node(kind, "/")}
            assert f"/{kind}/status" in pubs and "/diagnostics" in pubs
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown()
        res.release()

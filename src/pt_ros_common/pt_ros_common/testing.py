"""Checks shared by the node packages' own tests."""

from __future__ import annotations

import rclpy

from pt_core.nodes import node_specs

from .domain import reserve_domain

__all__ = ["check_node_interface"]


def check_node_interface(node_class, role: str, ros_args: tuple[str, ...] = ()) -> None:
    """Start ``node_class`` in-process and check the interface every pt_control node offers.

    Unconfigured: the parameter and lifecycle services, every parameter of pt_core's specs
    for ``role`` (the default law's, for the controller) and ``/diagnostics``.  After
    ``configure``: ``~/reset`` and ``~/status`` too; after ``cleanup`` they are gone again.
    The node joins a DDS domain reserved for the check
    (:func:`pt_ros_common.domain.reserve_domain`).
    """
    from rclpy.lifecycle import TransitionCallbackReturn

    args = [role] + (["--ros-args", *ros_args] if ros_args else [])
    res = reserve_domain()
    rclpy.init(args=args, domain_id=res.domain)
    try:
        node = node_class()
        try:
            def names(of):
                return {n for n, _ in of(role, "/")}

            services = names(node.get_service_names_and_types_by_node)
            assert {f"/{role}/set_parameters", f"/{role}/change_state",
                    f"/{role}/get_state"} <= services
            assert f"/{role}/reset" not in services
            assert {s.name for s in node_specs(role)} <= set(node.list_parameters([], 0).names)
            assert "/diagnostics" in names(node.get_publisher_names_and_types_by_node)
            assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
            assert f"/{role}/reset" in names(node.get_service_names_and_types_by_node)
            assert f"/{role}/status" in names(node.get_publisher_names_and_types_by_node)
            assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
            assert node.active
            assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
            assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
            assert f"/{role}/reset" not in names(node.get_service_names_and_types_by_node)
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown()
        res.release()

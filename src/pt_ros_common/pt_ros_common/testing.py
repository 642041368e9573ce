"""What the tests, the benchmarks and the demos share to run pt_control's nodes.

:func:`executable` (from :mod:`pt_ros_common.install`) finds a node executable as ``ros2
run`` does, :func:`derived_params` writes a copy of a parameter file with some values
changed, :func:`samples_by_time` (from :mod:`pt_ros_common.messages`) turns received
messages of the wire convention into one sample per sample time, and
:func:`check_node_interface` is the interface check of the node packages' own tests.
(The ROS-free checks, e.g. the lint test, are in :mod:`pt_core.testing`.)
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

import rclpy

from pt_core.nodes import node_specs

from .domain import reserve_domain
from .install import executable
from .messages import samples_by_time

__all__ = ["executable", "derived_params", "samples_by_time", "ros_context",
           "check_node_interface"]


def derived_params(base: Path | str, out: Path, **sections: dict) -> Path:
    """Write a copy of parameter file ``base`` with some values changed, per node section.

    ``derived_params(f, tmp / "p.yaml", plant={"duration": 4.0}, **{"/**": {...}})``: a
    section is found by its full name or by its last part (the shipped files name theirs
    ``/**/plant`` etc.: any namespace), and made if the file has none.  (A ``-p
    name:=value`` override does not beat a node-specific entry of a parameter file: rcl
    applies it as a ``/**`` wildcard, so tests change the file instead.)
    """
    import yaml
    doc = yaml.safe_load(Path(base).read_text())
    for node, values in sections.items():
        key = next((k for k in doc if k == node or k.split("/")[-1] == node), node)
        doc.setdefault(key, {"ros__parameters": {}})["ros__parameters"].update(values)
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return out


@contextmanager
def ros_context():
    """An rclpy context on a reserved domain (in-process nodes still join DDS), shut down
    on the way out.
    """
    with reserve_domain() as res:
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=res.domain)
        try:
            yield ctx
        finally:
            rclpy.try_shutdown(context=ctx)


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

"""The common ``main()`` of the pt_control nodes."""

from __future__ import annotations

import sys
from typing import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor

from .parameters import BadParameterFile
from .realtime import set_fifo_priority

__all__ = ["run_node"]


def _apply_sched_priority(node: "rclpy.node.Node") -> None:
    """SCHED_FIFO for every thread (DDS, executor) when ``sched_priority`` > 0."""
    priority = node.get_parameter("sched_priority").value \
        if node.has_parameter("sched_priority") else 0
    if priority <= 0:
        return
    changed, error = set_fifo_priority(priority)
    if error:
        node.get_logger().warning(f"{error}; running with the default scheduling "
                                  f"({changed} thread(s) changed)")
    else:
        node.get_logger().info(f"SCHED_FIFO priority {priority} on {changed} thread(s)")


def run_node(factory: Callable[[], "rclpy.node.Node"], argv: Sequence[str] | None = None) -> int:
    """Init rclpy, build the node, spin until shutdown; exit code 2 on bad parameters."""
    rclpy.init(args=list(sys.argv if argv is None else argv))
    node = None
    try:
        node = factory()
        kind = node.get_parameter("executor").value if node.has_parameter("executor") \
            else "single_threaded"
        executor = EventsExecutor() if kind == "events" else SingleThreadedExecutor()
        executor.add_node(node)
        _apply_sched_priority(node)
        if kind == "events":
            # a spin_once loop: EventsExecutor.spin() delivered no callbacks here
            while rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
        else:
            executor.spin()
    except BadParameterFile as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.try_shutdown()
    return 0

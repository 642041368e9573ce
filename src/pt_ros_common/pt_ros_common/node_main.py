"""The common ``main()`` of the pt_control nodes."""

from __future__ import annotations

import sys
from typing import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor

from .parameters import BadParameterFile

__all__ = ["run_node"]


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

"""The common ``main()`` of the pt_control nodes.

``run_node(PlantNode)`` initialises rclpy (with :mod:`pt_ros_common.signals` handling
SIGINT/SIGTERM instead of rclpy's handler), builds the node, and, unless its ``managed``
parameter is true, configures and activates it; then it spins until a stop signal or an
external shutdown, and leaves through the lifecycle ``shutdown`` transition (an active
controller publishes u = 0 on its way out).

Exit status: 0 after a stop signal or shutdown; 2 when a node that manages itself cannot
configure (its parameters break a rule: the reason is on stderr).
"""

from __future__ import annotations

import sys
import time
from typing import Callable, Sequence

from . import signals  # first: SIGINT during the imports below is seen, not a traceback

import rclpy  # noqa: E402
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor  # noqa: E402
from rclpy.experimental import EventsExecutor  # noqa: E402
from rclpy.lifecycle import TransitionCallbackReturn  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402

from .dds_profile import use_deep_history  # noqa: E402
from .realtime import set_fifo_priority  # noqa: E402

__all__ = ["run_node", "run_nodes", "spin_until_stopped"]

LOG_EVERY_S = 5.0


def _apply_sched_priority(node) -> None:
    """SCHED_FIFO for every thread (DDS, executor) when ``sched_priority`` > 0."""
    priority = node.params.deployment["sched_priority"]
    if priority <= 0:
        return
    changed, error = set_fifo_priority(priority)
    if error:
        node.get_logger().warning(f"{error}; running with the default scheduling "
                                  f"({changed} thread(s) changed)")
    else:
        node.get_logger().info(f"SCHED_FIFO priority {priority} on {changed} thread(s)")


def make_executor(executor: str, context=None):
    """The executor the ``executor`` parameter names."""
    return EventsExecutor(context=context) if executor == "events" \
        else SingleThreadedExecutor(context=context)


def spin_until_stopped(executor, node, context=None) -> None:
    """Spin until a stop signal or shutdown; an exception from a callback is logged, never
    fatal (a node must not die from what another node sends).
    """
    last_log = -1e9
    errors = 0
    while not signals.STOP and rclpy.ok(context=context):
        try:
            # a spin_once loop: EventsExecutor.spin() delivered no callbacks here
            executor.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, ExternalShutdownException):
            raise
        except Exception as exc:  # noqa: BLE001 - keep the node alive, say why
            errors += 1
            now = time.monotonic()
            if now - last_log >= LOG_EVERY_S:
                last_log = now
                node.get_logger().error(f"callback raised {exc!r} ({errors} so far); "
                                        "the node keeps running")


def run_node(factory: Callable[[], "rclpy.node.Node"], argv: Sequence[str] | None = None) -> int:
    """Init rclpy, build the node, bring it up (unless managed), spin, shut it down."""
    return run_nodes([factory], argv)


def run_nodes(factories: Sequence[Callable[..., "rclpy.node.Node"]],
              argv: Sequence[str] | None = None) -> int:
    """:func:`run_node` for several nodes in one process, on one executor.

    The nodes are built in order; a factory that takes an argument is given the nodes
    built before it (it may return None: that node is not wanted).  The first node's
    ``executor`` and ``sched_priority`` are the process's.  Each node that manages itself is
    configured and activated in order; on the way out they are shut down in reverse order.
    """
    signals.install()
    signals.STOP.running()
    if signals.STOP:
        return 0
    use_deep_history()   # the QoS depth a node asks for is the depth it gets
    rclpy.init(args=list(sys.argv if argv is None else argv),
               signal_handler_options=SignalHandlerOptions.NO)
    nodes: list = []
    try:
        for factory in factories:
            node = factory(list(nodes)) if _takes_argument(factory) else factory()
            if node is not None:
                nodes.append(node)
        first = nodes[0]
        executor = make_executor(first.params.deployment["executor"])
        for node in nodes:
            executor.add_node(node)
        _apply_sched_priority(first)
        if any(node.params.deployment["managed"] for node in nodes):
            signals.end_with_parent()   # an interrupted launch may leave no one to stop it
        for node in nodes:
            if node.params.deployment["managed"]:
                continue
            if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                print(f"error: {node.get_name()}: {node.configure_error}", file=sys.stderr)
                return 2
            node.trigger_activate()
        spin_until_stopped(executor, first)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in reversed(nodes):
            if node.state_label != "finalized" and rclpy.ok():
                node.trigger_shutdown()
            node.destroy_node()
        rclpy.try_shutdown()
        signals.ignore_from_now_on()
    return 0


def _takes_argument(factory) -> bool:
    import inspect
    try:
        params = inspect.signature(factory).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.default is inspect.Parameter.empty
               and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) for p in params)

"""The one ``main()`` of the pt_control nodes and tools.

:func:`run_ros` is the frame every process runs in: SIGINT/SIGTERM through
:mod:`pt_ros_common.signals` instead of rclpy's handler, Fast DDS's deep-history profile,
``rclpy.init``, the body, and the way out (rclpy shut down, later signals ignored).

``run_node(PlantNode)`` runs a lifecycle node in it: builds the node, and, unless its
``managed`` parameter is true, configures and activates it; then it spins until a stop
signal or an external shutdown, and leaves through the lifecycle ``shutdown`` transition (an
active controller publishes u = 0 on its way out).  A node may also end the spin itself
(``finished()``) and do a last piece of work before the shutdown (``drain(executor)``):
the recorder's ``duration`` and the backlog it writes.

Exit status: 0 after a stop signal or shutdown; 2 when a node that manages itself cannot
configure (its parameters break a rule: the reason is on stderr).  A tool (``tool="pt-record"``)
reports that, and any error that escapes, as ``pt-record: error: ...`` with exit status 1.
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
from .deployment import EXECUTOR, SCHED_PRIORITY  # noqa: E402
from .realtime import set_fifo_priority  # noqa: E402

__all__ = ["run_ros", "run_node", "run_nodes", "spin_until_stopped"]

LOG_EVERY_S = 5.0


def _apply_sched_priority(node) -> None:
    """SCHED_FIFO for every thread (DDS, executor) when ``sched_priority`` > 0."""
    priority = node.params.deployment.get("sched_priority", SCHED_PRIORITY.default)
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


def spin_until_stopped(executor, node, context=None,
                       until: Callable[[], bool] | None = None) -> None:
    """Spin until a stop signal, shutdown or ``until()``; an exception from a callback is
    logged, never fatal (a node must not die from what another node sends).
    """
    last_log = -1e9
    errors = 0
    while not signals.STOP and rclpy.ok(context=context):
        if until is not None and until():
            return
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


def run_ros(body: Callable[[], int], argv: Sequence[str] | None = None,
            tool: str | None = None) -> int:
    """Run ``body()`` in an rclpy process and return its exit status.

    Parameters
    ----------
    body : callable
        Builds the process's nodes, works, and destroys them (rclpy is initialised).
    argv : sequence of str, optional
        ``rclpy.init``'s arguments (default ``sys.argv``).
    tool : str, optional
        A tool's name: an exception that escapes ``body`` is printed as ``tool: error: ...``
        with exit status 1 instead of a traceback.
    """
    signals.install()
    signals.STOP.running()
    if signals.STOP:
        return 0
    use_deep_history()   # the QoS depth a node asks for is the depth it gets
    rclpy.init(args=list(sys.argv if argv is None else argv),
               signal_handler_options=SignalHandlerOptions.NO)
    try:
        return body()
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except Exception as exc:  # noqa: BLE001 - a tool reports it in one line, exit 1
        if tool is None:
            raise
        print(f"{tool}: error: {exc}", file=sys.stderr)
        return 1
    finally:
        rclpy.try_shutdown()
        signals.ignore_from_now_on()


def run_node(factory: Callable[[], "rclpy.node.Node"], argv: Sequence[str] | None = None,
             tool: str | None = None) -> int:
    """Init rclpy, build the node, bring it up (unless managed), spin, shut it down."""
    return run_nodes([factory], argv, tool)


def run_nodes(factories: Sequence[Callable[..., "rclpy.node.Node"]],
              argv: Sequence[str] | None = None, tool: str | None = None) -> int:
    """:func:`run_node` for several nodes in one process, on one executor.

    The nodes are built in order; a factory that takes an argument is given the nodes
    built before it (it may return None: that node is not wanted).  The first node's
    ``executor`` and ``sched_priority`` are the process's (a node without them: the events
    executor, the default scheduling).  Each node that manages itself is configured and
    activated in order; the spin ends early once a node's ``finished()`` says so, then each
    node's ``drain(executor)`` runs; on the way out they are shut down in reverse order.
    """
    nodes: list = []

    def body() -> int:
        try:
            for factory in factories:
                node = factory(list(nodes)) if _takes_argument(factory) else factory()
                if node is not None:
                    nodes.append(node)
            first = nodes[0]
            executor = make_executor(first.params.deployment.get("executor", EXECUTOR.default))
            for node in nodes:
                executor.add_node(node)
            _apply_sched_priority(first)
            if any(node.params.deployment["managed"] for node in nodes):
                signals.end_with_parent()   # an interrupted launch may leave no one to stop it
            for node in nodes:
                if node.params.deployment["managed"]:
                    continue
                if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                    if tool is not None:
                        print(f"{tool}: error: {node.configure_error}", file=sys.stderr)
                        return 1
                    print(f"error: {node.get_name()}: {node.configure_error}", file=sys.stderr)
                    return 2
                node.trigger_activate()
            ends = [n.finished for n in nodes if hasattr(n, "finished")]
            spin_until_stopped(executor, first, until=(lambda: any(f() for f in ends))
                               if ends else None)
            for node in nodes:
                if hasattr(node, "drain"):
                    node.drain(executor)
            return 0
        finally:
            for node in reversed(nodes):
                if node.state_label != "finalized" and rclpy.ok():
                    node.trigger_shutdown()
                node.destroy_node()

    return run_ros(body, argv, tool)


def _takes_argument(factory) -> bool:
    import inspect
    try:
        params = inspect.signature(factory).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.default is inspect.Parameter.empty
               and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) for p in params)

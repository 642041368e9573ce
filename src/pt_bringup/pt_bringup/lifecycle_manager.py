"""``lifecycle_manager``: bring managed nodes up in order, then leave.

::

    ros2 run pt_bringup lifecycle_manager --ros-args \\
        -p configure:="[record_node, controller, plant]" \\
        -p activate:="[record_node, controller, plant]"

Configures every node of ``configure`` in turn, then activates every node of ``activate``
in turn, each through its ``<node>/change_state`` service, moving to the next only when the
previous one has answered that it reached its state.  Names are resolved in the manager's
namespace.  Exit status: 0 once all are active (or after SIGINT / SIGTERM), 1 as soon as a
node refuses a transition or does not answer within ``timeout`` seconds; its reason is in
that node's own log.  ``pt_control.launch.py`` starts it, so that a recorder is active
before the plant starts its episode, and ends the launch when it exits with 1.
With ``-p linger:=true`` (the launch file's choice) it leaves the graph after the bring-up
and exits only on SIGINT / SIGTERM, with the rest of the launch.
"""

from __future__ import annotations

from pt_ros_common import signals  # noqa: F401  first: SIGINT while importing is no traceback

import sys  # noqa: E402
import time  # noqa: E402

import rclpy  # noqa: E402
from lifecycle_msgs.msg import Transition  # noqa: E402
from lifecycle_msgs.srv import ChangeState  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402

from pt_ros_common.services import ready_and_settled  # noqa: E402

__all__ = ["main", "bring_up"]

STEPS = (("configure", Transition.TRANSITION_CONFIGURE, "inactive"),
         ("activate", Transition.TRANSITION_ACTIVATE, "active"))


class Refused(RuntimeError):
    """A node refused a transition or did not answer."""


def _wait(executor, cond, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while not cond():
        if signals.STOP or time.monotonic() > end:
            return False
        executor.spin_once(timeout_sec=0.05)
    return True


def bring_up(node, executor, configure: list[str], activate: list[str], timeout: float) -> None:
    """Configure, then activate, the named nodes in order.

    Every node's ``change_state`` client is made first and the calls begin once all of them
    are ready and settled (:func:`pt_ros_common.services.ready_and_settled`: an answer sent
    before the server has matched its caller is lost).

    Raises
    ------
    Refused
        Naming the node and the transition.
    """
    log = node.get_logger()
    names = list(dict.fromkeys(configure + activate))
    clients = {name: node.create_client(ChangeState, f"{name}/change_state") for name in names}
    try:
        if not _wait(executor, ready_and_settled(list(clients.values())), timeout):
            if signals.STOP:
                return
            missing = [c.srv_name for c in clients.values() if not c.service_is_ready()]
            raise Refused(f"{', '.join(missing) or 'a service'} not offered within {timeout} s")
        for (word, transition, goal), step in zip(STEPS, (configure, activate)):
            for name in step:
                future = clients[name].call_async(ChangeState.Request(
                    transition=Transition(id=transition)))
                if not _wait(executor, future.done, timeout):
                    if signals.STOP:
                        return
                    raise Refused(f"{name} did not answer '{word}' within {timeout} s")
                if not future.result().success:
                    raise Refused(f"{name} could not {word} (its reason is in its log above)")
                log.info(f"{name}: {goal}")
    finally:
        for client in clients.values():
            node.destroy_client(client)


def main(argv=None) -> int:
    """Entry point (``ros2 run pt_bringup lifecycle_manager``)."""
    signals.STOP.running()
    if signals.STOP:
        return 0
    rclpy.init(args=sys.argv if argv is None else argv,
               signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("lifecycle_manager")
    signals.end_with_parent()
    try:
        configure = list(node.declare_parameter("configure", [""]).value)
        activate = list(node.declare_parameter("activate", [""]).value)
        timeout = float(node.declare_parameter("timeout", 60.0).value)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        linger = bool(node.declare_parameter("linger", False).value)
        bring_up(node, executor, [n for n in configure if n], [n for n in activate if n],
                 timeout)
        if linger:
            # leave the graph, then wait for the stop signal: a launch child that ends with
            # the launch, never on its own at the moment the launch signals it (CPython's
            # Popen.send_signal reaps a child that has just exited, and asyncio then reports
            # it as "process has died", exit code 255)
            node.destroy_node()
            rclpy.try_shutdown()
            while not signals.STOP:
                time.sleep(0.1)
        return 0
    except Refused as exc:
        node.get_logger().error(str(exc))
        print(f"lifecycle_manager: error: {exc}", file=sys.stderr)
        return 1
    finally:
        if rclpy.ok():
            node.destroy_node()
            rclpy.try_shutdown()
        signals.ignore_from_now_on()


if __name__ == "__main__":
    sys.exit(main())

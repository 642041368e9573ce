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
and exits only on SIGINT / SIGTERM, with the rest of the launch.  Its parameters are
:data:`SPECS` (a value that breaks its rule: exit 1 with the rule).  It is a plain node, not
a lifecycle one: it starts in :func:`pt_ros_common.node_main.run_ros`, like every node.
"""

from __future__ import annotations

from pt_ros_common import signals  # noqa: F401  first: SIGINT while importing is no traceback

import sys  # noqa: E402
import time  # noqa: E402

import rclpy  # noqa: E402
from lifecycle_msgs.msg import Transition  # noqa: E402
from lifecycle_msgs.srv import ChangeState  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from pt_core.params import ParamSpec  # noqa: E402
from pt_ros_common.node_main import run_ros  # noqa: E402
from pt_ros_common.parameters import NODE_OPTIONS, BadParameterFile, NodeParameters  # noqa: E402
from pt_ros_common.services import ready_and_settled  # noqa: E402

__all__ = ["SPECS", "main", "bring_up"]

STEPS = (("configure", Transition.TRANSITION_CONFIGURE, "inactive"),
         ("activate", Transition.TRANSITION_ACTIVATE, "active"))


#: The manager's parameters (read once, at start-up).
SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("configure", "string_array", (),
              "Nodes to configure, in this order (names resolve in the manager's namespace).",
              read_only=True),
    ParamSpec("activate", "string_array", (),
              "Nodes to activate, in this order, once every node of configure is inactive.",
              read_only=True),
    ParamSpec("timeout", "double", 60.0,
              "Seconds for the change_state services to be offered, and for each node to "
              "answer each transition.", read_only=True, lo=0.0, hi=86400.0),
    ParamSpec("linger", "bool", False,
              "After the bring-up: false = exit 0; true = leave the graph and exit only on "
              "SIGINT / SIGTERM (a launch child that ends with the launch).", read_only=True),
)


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
    return run_ros(_manage, argv)


def _manage() -> int:
    node = rclpy.create_node("lifecycle_manager", **NODE_OPTIONS)
    signals.end_with_parent()
    try:
        params = NodeParameters(node, "lifecycle_manager", specs=SPECS).configure()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        bring_up(node, executor, [n for n in params["configure"] if n],
                 [n for n in params["activate"] if n], params["timeout"])
        if params["linger"]:
            # leave the graph, then wait for the stop signal: a launch child that ends with
            # the launch, never on its own at the moment the launch signals it (CPython's
            # Popen.send_signal reaps a child that has just exited, and asyncio then reports
            # it as "process has died", exit code 255)
            node.destroy_node()
            rclpy.try_shutdown()
            while not signals.STOP:
                time.sleep(0.1)
        return 0
    except (Refused, BadParameterFile) as exc:
        node.get_logger().error(str(exc))
        print(f"lifecycle_manager: error: {exc}", file=sys.stderr)
        return 1
    finally:
        if rclpy.ok():
            node.destroy_node()


if __name__ == "__main__":
    sys.exit(main())

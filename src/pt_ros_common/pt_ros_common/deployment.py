"""How a node is deployed: the ROS parameters that are not part of the control problem.

QoS, executor and scheduling change how a node runs on a robot, never what it computes, so
pt_core does not know them.  They are declared on every node next to pt_core's parameters
and can sit in the same parameter file (usually in its ``/**`` section); :data:`LAYER`
registers them, and the parameters rclpy declares by itself, with pt_core's file reader
(entry point ``pt_core.parameter_layers``), so that ``pt-sim`` accepts and checks them too.

No rclpy import here: ``pt-sim`` loads this module on a machine without ROS.
"""

from __future__ import annotations

from pt_core.paramfile import ParameterLayer
from pt_core.params import ParamSpec

__all__ = ["QOS_RELIABILITY", "EXECUTOR", "SCHED_PRIORITY", "MANAGED", "EXPECTED_PUBLISHERS",
           "SPECS", "ROS_OWN", "is_ros_own", "LAYER"]

QOS_RELIABILITY = ParamSpec("qos.reliability", "string", "reliable",
                            "Reliability of the data topics: reliable | best_effort (all nodes "
                            "alike).", read_only=True, choices=("reliable", "best_effort"))
EXECUTOR = ParamSpec("executor", "string", "events",
                     "rclpy executor spinning the node: events (rclpy.experimental."
                     "EventsExecutor, the faster one, docs/BENCHMARKS.md) | single_threaded "
                     "(SingleThreadedExecutor).", read_only=True,
                     choices=("events", "single_threaded"))
SCHED_PRIORITY = ParamSpec("sched_priority", "int", 0,
                           "Real-time scheduling of the node process: 0 = the OS default; 1-99 "
                           "= SCHED_FIFO at this priority for all its threads (needs "
                           "CAP_SYS_NICE; if refused the node warns and keeps the default). For "
                           "real-time mode: in lockstep the loop is CPU-bound and FIFO nodes "
                           "would starve other processes.", read_only=True, lo=0, hi=99)

MANAGED = ParamSpec("managed", "bool", False,
                    "Lifecycle: false = the node configures and activates itself at start-up "
                    "(ros2 run); true = it waits, unconfigured, for a lifecycle manager "
                    "(ros2 lifecycle set, the launch file).", read_only=True)

EXPECTED_PUBLISHERS = ParamSpec(
    "expected_publishers", "int", 1,
    "Publishers each data topic of the node should have (an input: the node feeding it; an "
    "output: this node). With more, an input is intruded: its messages are dropped "
    "(foreign_publisher) and /diagnostics says ERROR (docs/RELIABILITY.md).",
    read_only=True, lo=1, hi=100)

#: The deployment parameters every pt_control node declares.
SPECS: tuple[ParamSpec, ...] = (QOS_RELIABILITY, EXECUTOR, SCHED_PRIORITY, MANAGED,
                                EXPECTED_PUBLISHERS)

#: Parameters rclpy declares by itself; allowed in files, never a pt_control value.
ROS_OWN = frozenset({"use_sim_time", "start_type_description_service"})


def is_ros_own(name: str) -> bool:
    """Whether ``name`` is a parameter of rclpy itself (:data:`ROS_OWN`, ``qos_overrides.*``)."""
    return name in ROS_OWN or name.startswith("qos_overrides.")


#: What pt_core's file reader learns from this package.
LAYER = ParameterLayer("ROS deployment (pt_ros_common)", SPECS, foreign=is_ros_own)

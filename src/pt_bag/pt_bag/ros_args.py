"""Small ROS helpers of the bag tools: command lines, message types, QoS.

Nothing here records or replays; :mod:`pt_bag.record_node` and :mod:`pt_bag.replay` share it.
"""

from __future__ import annotations

import importlib
from typing import Any, Iterable, Sequence

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["QUEUE_DEPTH", "split_ros_args", "import_message_type", "keep_last_qos",
           "adapt_request_qos", "describe_qos"]

#: History depth of the recorder's subscriptions.
QUEUE_DEPTH = 10000  # as deep as the writers (pt_ros_common.qos.DATA_QOS): ~10 s at 1 kHz


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """Split ``argv`` (without the program name) into own and ROS arguments.

    ROS arguments are the tokens inside ``--ros-args ... [--]`` blocks; they
    are returned including their ``--ros-args`` markers, ready for
    ``rclpy.init``. Unlike :func:`rclpy.utilities.remove_ros_args`, tokens such
    as ``old:=new`` outside a block stay with the tool's own arguments.
    """
    own: list[str] = []
    ros: list[str] = []
    inside = False
    for token in argv:
        if token == "--ros-args":
            inside = True
            ros.append(token)
        elif inside and token == "--":
            inside = False
            ros.append(token)
        elif inside:
            ros.append(token)
        else:
            own.append(token)
    return own, ros


def import_message_type(msgtype: str) -> type:
    """Import a ROS message class from its name (``"std_msgs/msg/Float64MultiArray"``).

    Raises
    ------
    ValueError
        The name is not of the form ``pkg/msg/Name``.
    ImportError, AttributeError
        The package or class is not installed.
    """
    parts = msgtype.split("/")
    if len(parts) != 3 or parts[1] != "msg":
        raise ValueError(f"not a message type name: {msgtype!r}")
    module = importlib.import_module(f"{parts[0]}.msg")
    return getattr(module, parts[2])


def keep_last_qos(reliable: bool, transient: bool, depth: int) -> QoSProfile:
    """A keep-last profile: reliable or best effort, transient local or volatile."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
    )


def describe_qos(qos: QoSProfile) -> str:
    """``reliable, keep_all, volatile`` (or ``best_effort, keep_last 10, transient_local``):
    a subscription's requested QoS as the recorder reports it on ``/diagnostics``.
    """
    history = qos.history.name.lower()
    if qos.history == HistoryPolicy.KEEP_LAST:
        history += f" {qos.depth}"
    return f"{qos.reliability.name.lower()}, {history}, {qos.durability.name.lower()}"


def adapt_request_qos(endpoint_profiles: Iterable[Any], depth: int = QUEUE_DEPTH,
                      keep_all: bool = False) -> QoSProfile:
    """Return a subscription QoS compatible with all given publisher profiles.

    Same rule as rosbag2's ``adapt_request_to_offers``: reliable only if all
    publishers offer reliable, transient local only if all offer it.  ``keep_all``:
    history keep-all instead of the last ``depth`` (a recorder: a callback that falls
    behind then loses nothing, the backlog waits in memory).
    """
    profiles = list(endpoint_profiles)
    reliable = bool(profiles) and all(
        p.reliability == ReliabilityPolicy.RELIABLE for p in profiles
    )
    transient = bool(profiles) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles
    )
    qos = keep_last_qos(reliable, transient, depth)
    if keep_all:
        qos.history = HistoryPolicy.KEEP_ALL
    return qos

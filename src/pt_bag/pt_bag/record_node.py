"""``record_node`` / ``pt-record``: record pt_control topics into a rosbag2 bag.

A stand-in for ``ros2 bag record`` (rosbag2 is not available from PyPI)
that writes the same kind of bag: format version 9, MCAP (or SQLite3)
storage, ``ros_distro: jazzy``, the publishers' offered QoS profiles and the
live ``RIHS01`` type hashes, so Jazzy's ``ros2 bag info/play`` can use it.

Usage::

    pt-record [--topics T [T ...]] [--out BAG_DIR] [--storage mcap|sqlite3]
              [--duration S] [--ros-args ...]

The same settings exist as ROS parameters (``topics``, ``out``,
``storage``, ``duration``); a ``--ros-args -p name:=value`` override wins
over the command-line option.

Behaviour
---------
* Topic names are resolved against the node's namespace (``state`` in
  namespace ``/sim`` is ``/sim/state``); the bag stores resolved names.
* A requested topic is subscribed as soon as it has a publisher (checked at
  start-up and every ``discovery_period`` s, default 0.2 s). Its type comes
  from the graph; any type whose Python package is installed works, and the
  bag needs the type in rosbags' Jazzy type store (Float64MultiArray,
  Clock, DiagnosticArray and all common interfaces are there).
* Subscriptions are raw (``raw=True``): the CDR bytes go to the bag without
  deserialising or re-serialising, so a malformed message cannot crash the
  recorder. Requested QoS: keep-last depth 10000, reliable when every
  publisher offers reliable, otherwise best effort (``/clock`` publishers
  usually offer best effort, so it is recorded best effort), transient
  local only when every publisher offers it.
* The receive timestamp of each message is ``node.get_clock().now()`` in ns
  at the start of the callback: wall-clock (system) time by default, sim
  time when the node runs with ``use_sim_time:=true``. The sample time of
  the pt_control convention stays in ``data[0]`` of each message.
* SIGINT / SIGTERM (or ``--duration`` running out) stop the recording:
  pending callbacks are drained, the bag is closed properly and one summary
  line (messages per topic) is printed to stdout.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import time
from datetime import datetime
from functools import partial
from pathlib import Path
from typing import Any, Iterable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, Executor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from pt_bag.bag_io import jazzy_typestore
from pt_bag.bag_writer import STORAGE_PLUGINS, BagWriter, qos_from_rclpy

__all__ = [
    "DEFAULT_TOPICS",
    "RecordNode",
    "import_message_type",
    "split_ros_args",
    "adapt_request_qos",
    "parse_args",
    "main",
]

DEFAULT_TOPICS: tuple[str, ...] = (
    "state",
    "output",
    "state_estimate",
    "control",
    "/plant/status",
    "/observer/status",
    "/controller/status",
    "/clock",
)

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


def adapt_request_qos(endpoint_profiles: Iterable[Any], depth: int = QUEUE_DEPTH) -> QoSProfile:
    """Return a subscription QoS compatible with all given publisher profiles.

    Same rule as rosbag2's ``adapt_request_to_offers``: reliable only if all
    publishers offer reliable, transient local only if all offer it.
    """
    profiles = list(endpoint_profiles)
    reliable = bool(profiles) and all(
        p.reliability == ReliabilityPolicy.RELIABLE for p in profiles
    )
    transient = bool(profiles) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles
    )
    return keep_last_qos(reliable, transient, depth)


class RecordNode(Node):
    """Subscribe to the requested topics (raw) and write every message to a bag.

    Parameters
    ----------
    topics
        Topic names (relative names are resolved in the node's namespace).
    out, storage, duration
        Defaults of the parameters of the same names (bag directory, storage
        plugin, seconds to record); :meth:`start` begins the recording.
    discovery_period
        Seconds between graph checks for topics that have no publisher yet.
    **node_kwargs
        Passed to :class:`rclpy.node.Node`.
    """

    def __init__(
        self,
        topics: Sequence[str] = DEFAULT_TOPICS,
        out: str = "",
        storage: str = "mcap",
        duration: float = 0.0,
        discovery_period: float = 0.2,
        **node_kwargs: Any,
    ) -> None:
        super().__init__("record_node", **node_kwargs)
        # The arguments are the parameter defaults; --ros-args -p overrides win.
        self.topics = list(self.declare_parameter("topics", list(topics)).value)
        self.out = str(self.declare_parameter("out", out).value)
        self.storage = str(self.declare_parameter("storage", storage).value)
        self.duration = float(self.declare_parameter("duration", float(duration)).value)
        self._discovery_period = discovery_period
        self._writer: BagWriter | None = None
        self._pending: list[str] = []
        for name in self.topics:
            resolved = self.resolve_topic_name(name)
            if resolved not in self._pending:
                self._pending.append(resolved)
        self._subs: dict[str, Any] = {}
        self._write_errors = 0
        self._unrecordable: set[str] = set()
        self._clock = self.get_clock()
        self._timer: Any = None

    def start(self, writer: BagWriter) -> None:
        """Start recording into the open ``writer``."""
        self._writer = writer
        self._discover()
        self._timer = self.create_timer(self._discovery_period, self._discover)

    # ------------------------------------------------------------------ graph
    def _discover(self) -> None:
        """Subscribe to every pending topic that now has a publisher."""
        if not self._pending or self._writer is None:
            return
        try:
            types = dict(self.get_topic_names_and_types())
        except Exception as exc:  # noqa: BLE001 - graph errors are transient
            self.get_logger().warning(f"graph query failed: {exc}")
            return
        for name in list(self._pending):
            if name in types:
                try:
                    self._try_subscribe(name, types[name])
                except Exception as exc:  # noqa: BLE001 - keep recording the others
                    self.get_logger().error(f"cannot record {name}: {exc}")
                    self._pending.remove(name)
                    self._unrecordable.add(name)

    def _try_subscribe(self, name: str, type_names: list[str]) -> None:
        publishers = self.get_publishers_info_by_topic(name)
        if not publishers:
            return  # only subscribers so far: wait for a publisher and its QoS
        msgtype = type_names[0]
        if len(type_names) > 1:
            self.get_logger().warning(f"{name} has several types {type_names}; using {msgtype}")
        publishers = [p for p in publishers if p.topic_type == msgtype]
        msg_class = import_message_type(msgtype)
        live_hash = str(publishers[0].topic_type_hash)
        store_hash = jazzy_typestore().hash_rihs01(msgtype)
        if live_hash != store_hash:
            self.get_logger().warning(
                f"{name}: live type hash {live_hash} differs from the Jazzy "
                f"definition {store_hash}; the bag stores the latter"
            )
        assert self._writer is not None
        self._writer.add_topic(name, msgtype, [qos_from_rclpy(p.qos_profile) for p in publishers])
        qos = adapt_request_qos(p.qos_profile for p in publishers)
        self._subs[name] = self.create_subscription(
            msg_class, name, partial(self._on_message, name), qos, raw=True
        )
        self._pending.remove(name)
        self.get_logger().info(
            f"recording {name} [{msgtype}] ({qos.reliability.name.lower()}, depth {qos.depth})"
        )

    # --------------------------------------------------------------- messages
    def _on_message(self, topic: str, data: bytes) -> None:
        stamp = self._clock.now().nanoseconds
        try:
            self._writer.write(topic, stamp, data)  # type: ignore[union-attr]
        except Exception as exc:  # noqa: BLE001 - never let one message stop recording
            self._write_errors += 1
            if self._write_errors <= 5:
                self.get_logger().error(f"failed to write a message of {topic}: {exc}")

    # ---------------------------------------------------------------- summary
    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(self._writer.counts.values()) if self._writer else 0

    def summary(self) -> str:
        """Return the one-line summary of what was recorded."""
        counts = self._writer.counts if self._writer else {}
        path = self._writer.path if self._writer else self.out
        parts = [f"{name}={counts.get(name, 0)}" for name in self._subs]
        line = f"pt-record: {path}: " + (" ".join(parts) or "no topics")
        line += f" (total {sum(counts.values())}, write errors {self._write_errors})"
        if self._pending:
            line += " never published: " + ",".join(self._pending)
        if self._unrecordable:
            line += " not recordable: " + ",".join(sorted(self._unrecordable))
        return line

    def stop_subscriptions(self) -> None:
        """Destroy the subscriptions and the discovery timer."""
        if self._timer is not None:
            self._timer.cancel()
        for sub in self._subs.values():
            self.destroy_subscription(sub)


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """Parse the non-ROS command-line arguments."""
    parser = argparse.ArgumentParser(
        prog="pt-record",
        description="Record topics into a rosbag2 (version 9, Jazzy) bag.",
        epilog="ROS arguments go after --ros-args (e.g. --ros-args -r __ns:=/sim).",
    )
    parser.add_argument(
        "--topics", nargs="+", default=list(DEFAULT_TOPICS), metavar="TOPIC",
        help="topics to record (default: %(default)s)",
    )
    parser.add_argument(
        "--out", default="",
        help="bag directory to create (default: rosbag2_YYYY_MM_DD-HH_MM_SS)",
    )
    parser.add_argument(
        "--storage", choices=sorted(STORAGE_PLUGINS), default="mcap",
        help="storage plugin (default: %(default)s)",
    )
    parser.add_argument(
        "--duration", type=float, default=0.0,
        help="seconds to record; 0 = until SIGINT/SIGTERM (default: %(default)s)",
    )
    return parser.parse_args(list(argv))


class _StopFlag:
    """Set by SIGINT/SIGTERM; the spin loop polls it."""

    def __init__(self) -> None:
        self.signal: int | None = None

    def __call__(self, signum: int, _frame: Any) -> None:
        self.signal = signum


def _spin(node: RecordNode, executor: Executor, stop: _StopFlag,
          duration: float) -> None:
    deadline = time.monotonic() + duration if duration > 0 else None
    while stop.signal is None and rclpy.ok(context=node.context):
        if deadline is not None and time.monotonic() >= deadline:
            break
        executor.spin_once(timeout_sec=0.05)


def _drain(node: RecordNode, executor: Executor, max_s: float = 60.0) -> None:
    """Write what is still queued when the recording stops, until 50 ms pass without data.

    A recorder behind a fast lockstep loop can be seconds behind it (its readers hold up to
    10000 samples per topic); stopping after a fixed 0.5 s cut a demo bag short by 646 samples.
    """
    end = time.monotonic() + max_s
    idle = 0
    while idle < 5 and time.monotonic() < end and rclpy.ok(context=node.context):
        before = node.message_count
        executor.spin_once(timeout_sec=0.01)
        idle = idle + 1 if node.message_count == before else 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the recorder; return the exit code (0 ok, 1 error)."""
    own, ros = split_ros_args(sys.argv[1:] if argv is None else argv)
    args = parse_args(own)
    stop = _StopFlag()
    rclpy.init(args=["pt-record", *ros], signal_handler_options=SignalHandlerOptions.NO)
    old_handlers = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    writer: BagWriter | None = None
    node: RecordNode | None = None
    try:
        node = RecordNode(args.topics, args.out, args.storage, args.duration)
        out = node.out or datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
        if Path(out).exists():
            print(f"pt-record: error: {out} exists already, not overwriting", file=sys.stderr)
            return 1
        writer = BagWriter(
            out, storage=node.storage, custom_data={"recorder": "pt_bag.record_node"}
        )
        writer.open()
        node.start(writer)
        # The C++ events executor: with SingleThreadedExecutor's per-callback cost the
        # recorder fell behind a 500 Hz lockstep loop (6 topics) on a loaded machine and lost
        # samples from its readers' queues.
        executor = EventsExecutor(context=node.context)
        executor.add_node(node)
        try:
            _spin(node, executor, stop, node.duration)
            _drain(node, executor)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        node.stop_subscriptions()
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except Exception as exc:  # noqa: BLE001 - report, close the bag, exit non-zero
        print(f"pt-record: error: {exc}", file=sys.stderr)
        return 1
    finally:
        if writer is not None:
            writer.close()
        if node is not None:
            if writer is not None:
                print(node.summary(), flush=True)
            node.destroy_node()
        for sig, handler in old_handlers.items():
            signal.signal(sig, handler)
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())

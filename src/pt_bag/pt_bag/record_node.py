"""``record_node`` / ``pt-record``: record pt_control topics into a rosbag2 bag.

A stand-in for ``ros2 bag record`` (rosbag2 is not available from PyPI)
that writes the same kind of bag: format version 9, MCAP (or SQLite3)
storage, ``ros_distro: jazzy``, the publishers' offered QoS profiles and the
live ``RIHS01`` type hashes, so Jazzy's ``ros2 bag info/play`` can use it.

Usage::

    pt-record [--topics T [T ...]] [--out BAG_DIR] [--storage mcap|sqlite3]
              [--duration S] [--ros-args ...]

The same settings exist as ROS parameters (``topics``, ``out``,
``storage``, ``duration``; :data:`SPECS` has them all, with their rules); a
``--ros-args -p name:=value`` override wins over the command-line option, and a
value that breaks its rule fails ``configure`` with the rule.

Lifecycle (a managed node, like the loop's nodes)
------------------------------------------------
* ``configure`` opens the bag: a directory that exists already, or a storage
  that cannot be created, fails the transition with the reason (without a
  lifecycle manager the process exits 1 with it).
* ``activate`` subscribes to every requested topic that has a publisher and
  waits (up to ``match_timeout`` s) until each of those subscriptions is
  matched with every publisher the graph shows, so that what is published
  after the recorder is active is recorded: the launch file activates the plant
  only then.  Topics that appear later are picked up every ``discovery_period``.
  The topics of ``require_topics`` (the demo and the launch file name the loop's)
  must have a publisher this node sees: activation waits for them, within the same
  ``match_timeout``, and fails naming the missing ones (under load this node's
  discovery can lag its peers' by seconds: docs/RELIABILITY.md).
* ``deactivate`` writes what is queued and stops recording; ``cleanup`` /
  ``shutdown`` also close the bag and print one summary line (messages per
  topic) to stdout.
* Without a lifecycle manager (``managed: false``, the default) the node
  configures and activates itself; SIGINT / SIGTERM (or ``--duration``
  running out) end it through ``shutdown``.

Behaviour
---------
* Topic names are resolved against the node's namespace (``state`` in
  namespace ``/sim`` is ``/sim/state``); the bag stores resolved names.
* Each topic's type comes from the graph; any type whose Python package is
  installed works, and the bag needs the type in rosbags' Jazzy type store
  (Float64MultiArray, Clock, DiagnosticArray and all common interfaces are there).
* Subscriptions are raw (``raw=True``): the CDR bytes go to the bag without
  deserialising or re-serialising, so a malformed message cannot crash the
  recorder. Requested QoS (:func:`pt_bag.ros_args.adapt_request_qos`): keep-all
  history (a callback that falls behind a long lockstep episode loses nothing),
  reliable when every publisher offers reliable, otherwise best effort, transient
  local only when every publisher offers it; ``/diagnostics`` reports it per topic
  (``qos.<topic>``).  Each reader may hold 200000 samples, not Fast DDS's default
  5000 (:mod:`pt_ros_common.dds_profile`): a reader more than that behind loses every
  later sample.
* It spins on rclpy's events executor (:mod:`pt_ros_common.node_main`'s default): with
  the SingleThreadedExecutor's cost per callback a recorder falls behind a 500 Hz lockstep
  loop of six topics on a loaded machine and loses samples from its readers' queues.
* The receive timestamp of each message is ``node.get_clock().now()`` in ns
  at the start of the callback: wall-clock (system) time by default, sim
  time when the node runs with ``use_sim_time:=true``. The sample time of
  the pt_control convention stays in ``data[0]`` of each message.
"""

from __future__ import annotations

from pt_ros_common import signals  # noqa: F401  first: SIGINT while importing is no traceback

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from datetime import datetime  # noqa: E402
from functools import partial  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, Sequence  # noqa: E402

import rclpy  # noqa: E402
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn  # noqa: E402

from pt_core.params import ParamSpec  # noqa: E402
from pt_ros_common.deployment import MANAGED  # noqa: E402
from pt_ros_common.health import Health  # noqa: E402
from pt_ros_common.lifecycle import WALL, refuse_bad_transitions, transition  # noqa: E402
from pt_ros_common.node_main import run_node  # noqa: E402
from pt_ros_common.parameters import NODE_OPTIONS, BadParameterFile, NodeParameters  # noqa: E402

from pt_bag.bag_io import jazzy_typestore  # noqa: E402
from pt_bag.bag_writer import STORAGE_PLUGINS, BagWriter, qos_from_rclpy  # noqa: E402
from pt_bag.ros_args import (QUEUE_DEPTH, adapt_request_qos, describe_qos,  # noqa: E402
                             import_message_type, keep_last_qos, split_ros_args)

__all__ = ["DEFAULT_TOPICS", "SPECS", "QUEUE_DEPTH", "RecordNode", "import_message_type",
           "split_ros_args", "adapt_request_qos", "keep_last_qos", "parse_args", "main"]

#: What the recorder records by default: every topic of the pt_control loop.
DEFAULT_TOPICS: tuple[str, ...] = (
    "state",
    "output",
    "state_estimate",
    "control",
    "plant/status",
    "observer/status",
    "controller/status",
    "/clock",
)

TOPICS = ParamSpec("topics", "string_array", DEFAULT_TOPICS,
                   "Topics to record (a relative name resolves in the node's namespace; read "
                   "at configure).")
OUT = ParamSpec("out", "string", "",
                "Bag directory to create; it must not exist (\"\" = rosbag2_YYYY_MM_DD-HH_MM_SS; "
                "read at configure).")
STORAGE = ParamSpec("storage", "string", "mcap", "Storage plugin of the bag (read at configure).",
                    choices=tuple(sorted(STORAGE_PLUGINS)))
DURATION = ParamSpec("duration", "double", 0.0,
                     "Seconds to record after activation; 0 = until SIGINT/SIGTERM.",
                     lo=0.0, hi=1e9)
MATCH_TIMEOUT = ParamSpec("match_timeout", "double", 20.0,
                          "Activation: seconds to wait for a publisher of every required topic "
                          "and for every subscription to match every publisher.",
                          lo=0.0, hi=3600.0)
REQUIRE_TOPICS = ParamSpec("require_topics", "string_array", (),
                           "Topics that must have a publisher for activation to succeed (each "
                           "one of topics; read at configure).")

#: The recorder's parameters (the defaults of the first four are the command line's).
SPECS: tuple[ParamSpec, ...] = (TOPICS, OUT, STORAGE, DURATION, MANAGED, MATCH_TIMEOUT,
                                REQUIRE_TOPICS)

SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE


class RecordNode(LifecycleNode):
    """Subscribe to the requested topics (raw) and write every message to a bag.

    Parameters
    ----------
    topics
        Topic names (relative names are resolved in the node's namespace).
    out, storage, duration
        Defaults of the parameters of the same names (bag directory, storage
        plugin, seconds to record after activation; 0 = until stopped).
    discovery_period
        Seconds between graph checks for topics that have no publisher yet.
    **node_kwargs
        Passed to :class:`rclpy.lifecycle.LifecycleNode`.

    Attributes
    ----------
    params : pt_ros_common.parameters.NodeParameters
        The parameters of :data:`SPECS`.
    """

    def __init__(self, topics: Sequence[str] = DEFAULT_TOPICS, out: str = "",
                 storage: str = "mcap", duration: float = 0.0, discovery_period: float = 0.2,
                 **node_kwargs: Any) -> None:
        super().__init__("record_node", **(NODE_OPTIONS | node_kwargs))
        # the arguments are the parameter defaults; --ros-args -p overrides win
        defaults = {"topics": tuple(topics), "out": out, "storage": storage,
                    "duration": float(duration)}
        self.params = NodeParameters(self, "record_node", specs=[
            dataclasses.replace(s, default=defaults[s.name]) if s.name in defaults else s
            for s in SPECS])
        self.topics: list[str] = []
        self.out = out
        self.storage = storage
        self.require: list[str] = []
        self._discovery_period = discovery_period
        self._writer: BagWriter | None = None
        self._pending: list[str] = []
        self._subs: dict[str, Any] = {}
        self._write_errors = 0
        self._unrecordable: set[str] = set()
        self._clock = self.get_clock()
        self._timer: Any = None
        self.active = False
        self.active_since: float | None = None
        self._ends_at: float | None = None
        self.configure_error = ""
        self.state_label = "unconfigured"
        refuse_bad_transitions(self)
        self.health = Health(self, self._diag_values)
        self.create_timer(1.0, self.health.publish, clock=WALL)

    # -------------------------------------------------------------- lifecycle
    @property
    def duration(self) -> float:
        """Seconds to record after activation (0: until stopped)."""
        return self.get_parameter("duration").value

    @property
    def match_timeout(self) -> float:
        """Activation's wait for publishers and matches (s)."""
        return self.get_parameter("match_timeout").value

    @transition
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            v = self.params.configure()
        except BadParameterFile as exc:
            self.configure_error = str(exc)
            self.get_logger().error(f"configure failed: {exc}")
            return FAILURE
        self.topics, self.out, self.storage = v["topics"], v["out"], v["storage"]
        self.require = [self.resolve_topic_name(t) for t in v["require_topics"] if t]
        out = self.out or datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
        pending = []
        for name in self.topics:
            resolved = self.resolve_topic_name(name)
            if resolved not in pending:
                pending.append(resolved)
        try:
            unrecorded = [t for t in self.require if t not in pending]
            if unrecorded:
                raise RuntimeError(f"require_topics {unrecorded} are not among the topics")
            if Path(out).exists():
                raise RuntimeError(f"{out} exists already, not overwriting")
            writer = BagWriter(out, storage=self.storage,
                               custom_data={"recorder": "pt_bag.record_node"})
            writer.open()
        except Exception as exc:  # noqa: BLE001 - the transition fails with the reason
            self.params.unconfigure()
            self.configure_error = f"cannot record into {out}: {exc}"
            self.get_logger().error(f"configure failed: {self.configure_error}")
            return FAILURE
        self._writer = writer
        self._pending = pending
        self.state_label = "inactive"
        self.get_logger().info(f"bag {writer.path} open ({self.storage})")
        return SUCCESS

    @transition
    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        end = time.monotonic() + self.match_timeout
        self._discover()
        while self._missing() and time.monotonic() < end and not signals.STOP:
            time.sleep(0.02)     # the graph cache updates without spinning
            self._discover()
        if signals.STOP:
            # Ctrl-C while waiting, and the publishers are leaving too: no failure for a
            # lifecycle manager to report; the process ends and closes the bag
            self.get_logger().info("interrupted while waiting for the publishers")
        elif self._missing():
            self.configure_error = (f"no publisher of the required topics {self._missing()} "
                                    f"after {self.match_timeout} s")
            self.get_logger().error(f"activate failed: {self.configure_error}")
            return FAILURE
        self._timer = self.create_timer(self._discovery_period, self._discover, clock=WALL)
        self._wait_matched(end)
        self.active = True
        self.active_since = time.monotonic()
        duration = self.duration
        self._ends_at = self.active_since + duration if duration > 0 else None
        self.state_label = "active"
        return SUCCESS

    @transition
    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self.stop_subscriptions()
        self.state_label = "inactive"
        return SUCCESS

    @transition
    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._close()
        self.params.unconfigure()
        self.state_label = "unconfigured"
        return SUCCESS

    @transition
    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self.stop_subscriptions()
        self._close()
        self.state_label = "finalized"
        return SUCCESS

    def _close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            print(self.summary(), flush=True)
            self._writer = None

    def _missing(self) -> list[str]:
        """The required topics not subscribed yet."""
        return [t for t in self.require if t not in self._subs]

    def _wait_matched(self, end: float) -> None:
        """Until every subscription sees every publisher the graph shows (until ``end``)."""
        while time.monotonic() < end:
            if signals.STOP or all(sub.get_publisher_count() >= self.count_publishers(name)
                                   for name, sub in self._subs.items()):
                return
            time.sleep(0.01)
        late = [n for n, s in self._subs.items()
                if s.get_publisher_count() < self.count_publishers(n)]
        self.get_logger().warning(f"not matched with every publisher after {self.match_timeout}"
                                  f" s: {late}; recording anyway")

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
                f"definition {store_hash}; the bag stores the latter")
        assert self._writer is not None
        self._writer.add_topic(name, msgtype, [qos_from_rclpy(p.qos_profile) for p in publishers])
        qos = adapt_request_qos((p.qos_profile for p in publishers), keep_all=True)
        self._subs[name] = self.create_subscription(
            msg_class, name, partial(self._on_message, name), qos, raw=True)
        self._pending.remove(name)
        self.get_logger().info(f"recording {name} [{msgtype}] ({describe_qos(qos)})")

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
    def _diag_values(self) -> list[tuple[str, Any]]:
        """``/diagnostics``: the state, the bag, and how many messages of each topic it has
        (the demo waits on these before it stops the recorder).
        """
        counts = self._writer.counts if self._writer else {}
        return ([("lifecycle", self.state_label), ("bag", str(self._writer.path) if self._writer
                                                    else ""), ("write_errors", self._write_errors)]
                + [(f"recorded.{name}", n) for name, n in sorted(counts.items())]
                + [(f"qos.{name}", describe_qos(sub.qos_profile))
                   for name, sub in sorted(self._subs.items())])

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(self._writer.counts.values()) if self._writer else 0

    def summary(self) -> str:
        """Return the one-line summary of what was recorded."""
        counts = self._writer.counts if self._writer else {}
        path = self._writer.path if self._writer else self.out
        parts = [f"{name}={n}" for name, n in counts.items()]
        line = f"pt-record: {path}: " + (" ".join(parts) or "no topics")
        line += f" (total {sum(counts.values())}, write errors {self._write_errors})"
        never = [name for name in self._pending if name not in counts]
        if never:
            line += " never published: " + ",".join(never)
        if self._unrecordable:
            line += " not recordable: " + ",".join(sorted(self._unrecordable))
        return line

    def stop_subscriptions(self) -> None:
        """Write what is queued, then destroy the subscriptions and the discovery timer."""
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        for name, sub in self._subs.items():
            self.destroy_subscription(sub)
            self._pending.append(name)
        self._subs.clear()

    # ------------------------------------------------- run by pt_ros_common.node_main
    def finished(self) -> bool:
        """Whether ``duration`` (> 0, as it was at activation) has passed since activation:
        the spin ends.  Asked between callbacks: cheap.
        """
        return self._ends_at is not None and time.monotonic() >= self._ends_at

    def drain(self, executor, max_s: float = 60.0, quiet_s: float = 0.3) -> None:
        """Write what is still queued when the recording stops, until ``quiet_s`` pass
        without data (an active recorder only).

        A recorder behind a fast lockstep loop can be seconds behind it (its readers hold up
        to 200000 samples per topic), so a fixed wait would cut the bag short; and a sample
        it lost comes again with its writer's next announcement (every 0.1 s with
        pt_control's DDS profile) while the writer waits for it at shutdown.
        """
        if not self.active:
            return
        end = time.monotonic() + max_s
        last = time.monotonic()
        while time.monotonic() - last < quiet_s and time.monotonic() < end \
                and rclpy.ok(context=self.context):
            before = self.message_count
            executor.spin_once(timeout_sec=0.01)
            if self.message_count != before:
                last = time.monotonic()


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """Parse the non-ROS command-line arguments."""
    parser = argparse.ArgumentParser(
        prog="pt-record",
        description="Record topics into a rosbag2 (version 9, Jazzy) bag.",
        epilog="ROS arguments go after --ros-args (e.g. --ros-args -r __ns:=/sim).")
    parser.add_argument("--topics", nargs="+", default=list(DEFAULT_TOPICS), metavar="TOPIC",
                        help="topics to record (default: %(default)s)")
    parser.add_argument("--out", default="",
                        help="bag directory to create (default: rosbag2_YYYY_MM_DD-HH_MM_SS)")
    parser.add_argument("--storage", choices=sorted(STORAGE_PLUGINS), default="mcap",
                        help="storage plugin (default: %(default)s)")
    parser.add_argument("--duration", type=float, default=0.0,
                        help="seconds to record; 0 = until SIGINT/SIGTERM (default: %(default)s)")
    return parser.parse_args(list(argv))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the recorder; return the exit code (0 ok, 1 error)."""
    own, ros = split_ros_args(sys.argv[1:] if argv is None else argv)
    args = parse_args(own)
    return run_node(lambda: RecordNode(args.topics, args.out, args.storage, args.duration),
                    ["pt-record", *ros], tool="pt-record")


if __name__ == "__main__":
    sys.exit(main())

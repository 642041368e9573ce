"""``pt-replay``: publish a bag's messages again, at recorded timing or in lockstep.

Usage::

    pt-replay BAG [--rate R] [--topics T [T ...]] [--remap OLD:=NEW ...]
                  [--lockstep-with TOPIC] [--lockstep-timeout S]
                  [--wait-subscribers N] [--wait-timeout S] [--delay S]
                  [--ros-args ...]

Timed mode (default)
    Message ``k`` is published ``(ts_k - ts_0) / R`` seconds after the start,
    ``ts`` being the bag's receive timestamps; ``--rate 2`` plays twice as
    fast, ``--rate 0`` as fast as possible. Reliable delivery holds at any
    rate, but a flooded subscriber may get part of the messages only after
    the DDS repair (Fast DDS heartbeat period: 3 s); the tool waits up to
    10 s at the end until every reliable subscriber acknowledged everything.

Lockstep mode (``--lockstep-with TOPIC``)
    For testing one node against recorded inputs without timing effects:
    the bag is cut into *steps* -- consecutive messages whose sample time
    ``data[0]`` is equal (messages of other types are single steps) -- and
    after publishing a step the tool waits until a new message arrives on
    ``TOPIC`` (the answer of the node under test) before publishing the next.
    No answer within ``--lockstep-timeout`` seconds is an error (exit code 3)
    naming the step. ``TOPIC`` itself is never replayed. Recorded timing is
    ignored unless ``--rate`` is given explicitly (then it is a lower bound
    on the spacing). The node under test must publish one answer per step.

Publishers reuse the recorded QoS (reliable / transient local when every
recorded publisher offered it; keep-last depth 1000). Before starting, the
tool waits until every replayed topic has ``--wait-subscribers`` matched
subscriptions (default 0; 1 in lockstep mode) and, in lockstep mode, until
``TOPIC`` has a publisher, then ``--delay`` s more (default 0.3 s) so that
discovery completes on the subscribers' side too. The CDR bytes of the bag are published as they
are (no re-serialisation). Exit codes: 0 ok, 1 error, 2 usage, 3 lockstep
timeout.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from dataclasses import dataclass
from typing import Any, Iterator, Sequence

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from rosbags.interfaces import QosDurability, QosReliability

from pt_bag.bag_io import (
    FLOAT64_MULTI_ARRAY,
    bag_connections,
    iter_raw,
    jazzy_typestore,
    resolve_topic,
)
from pt_bag.ros_args import (adapt_request_qos, import_message_type, keep_last_qos,
                             split_ros_args)

__all__ = ["ReplayError", "LockstepTimeout", "parse_args", "parse_remaps", "main"]

QUEUE_DEPTH = 1000


class ReplayError(RuntimeError):
    """Replay cannot start or continue (exit code 1)."""


class LockstepTimeout(ReplayError):
    """The node under test did not answer a step in time (exit code 3)."""


@dataclass
class _Track:
    """One replayed topic."""

    bag_topic: str
    out_topic: str
    msgtype: str
    publisher: Any = None
    sent: int = 0


def parse_remaps(items: Sequence[str]) -> dict[str, str]:
    """Parse ``OLD:=NEW`` items into ``{"/OLD": "/NEW"}`` (names made absolute).

    Raises
    ------
    ValueError
        An item lacks ``:=`` or a side is empty.
    """
    out: dict[str, str] = {}
    for item in items:
        old, sep, new = item.partition(":=")
        if not sep or not old.strip() or not new.strip():
            raise ValueError(f"--remap expects OLD:=NEW, got {item!r}")
        out["/" + old.strip().lstrip("/")] = new.strip()
    return out


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """Parse the non-ROS command-line arguments."""
    p = argparse.ArgumentParser(
        prog="pt-replay", description="Publish the messages of a rosbag2 bag again."
    )
    p.add_argument("bag", help="bag directory")
    p.add_argument("--rate", type=float, default=None,
                   help="playback speed factor; 0 = as fast as possible (default 1.0; "
                        "in lockstep mode recorded timing is ignored unless given)")
    p.add_argument("--topics", nargs="+", default=None, metavar="TOPIC",
                   help="replay only these topics (default: all)")
    p.add_argument("--remap", action="append", default=[], metavar="OLD:=NEW",
                   help="publish bag topic OLD on NEW (repeatable)")
    p.add_argument("--lockstep-with", default=None, metavar="TOPIC",
                   help="after each step wait for a message on TOPIC")
    p.add_argument("--lockstep-timeout", type=float, default=5.0,
                   help="seconds to wait for each answer (default: %(default)s)")
    p.add_argument("--wait-subscribers", type=int, default=None, metavar="N",
                   help="wait for N subscribers on every replayed topic "
                        "(default 0; 1 in lockstep mode)")
    p.add_argument("--delay", type=float, default=0.3,
                   help="seconds between matching the subscribers and the first message, "
                        "so that both sides finish discovery (default: %(default)s)")
    p.add_argument("--wait-timeout", type=float, default=10.0,
                   help="seconds to wait for subscribers / the answer publisher "
                        "(default: %(default)s)")
    args = p.parse_args(list(argv))
    if args.rate is not None and args.rate < 0:
        p.error("--rate must be >= 0")
    try:
        args.remaps = parse_remaps(args.remap)
    except ValueError as exc:
        p.error(str(exc))
    return args


def _publisher_qos(offered: Sequence[Any]) -> QoSProfile:
    """Return the publisher QoS for recorded offers (rosbags ``Qos`` tuples)."""
    reliable = not offered or all(q.reliability == QosReliability.RELIABLE for q in offered)
    transient = bool(offered) and all(
        q.durability == QosDurability.TRANSIENT_LOCAL for q in offered
    )
    return keep_last_qos(reliable, transient, QUEUE_DEPTH)


def _sample_time(msgtype: str, raw: bytes) -> float | None:
    """Return ``data[0]`` of a CDR Float64MultiArray, or ``None``."""
    if msgtype != FLOAT64_MULTI_ARRAY:
        return None
    try:
        msg = jazzy_typestore().deserialize_cdr(raw, msgtype)
        return float(msg.data[0]) if len(msg.data) else None
    except Exception:  # noqa: BLE001 - a malformed record is just not groupable
        return None


class Replayer:
    """Replay a bag through one node; see the module docstring.

    Parameters
    ----------
    node
        The node that owns the publishers and the answer subscription.
    args
        Parsed command-line arguments (:func:`parse_args`).
    """

    def __init__(self, node: Node, args: argparse.Namespace) -> None:
        self.node = node
        self.args = args
        self.lockstep = args.lockstep_with is not None
        self.rate = args.rate if args.rate is not None else (0.0 if self.lockstep else 1.0)
        n_subs = args.wait_subscribers
        self.wait_subscribers = n_subs if n_subs is not None else (1 if self.lockstep else 0)
        self.answers = 0
        self.answer_topic = (
            node.resolve_topic_name(args.lockstep_with) if self.lockstep else ""
        )
        self.tracks: dict[str, _Track] = {}
        self.steps = 0
        self.play_seconds = 0.0
        self.stop_signal: int | None = None

    # ------------------------------------------------------------------ setup
    def setup(self) -> None:
        """Create the publishers (and the answer subscription) and wait for matches."""
        connections = bag_connections(self.args.bag)
        names = list(connections)
        wanted = set(names)
        if self.args.topics is not None:
            wanted = set()
            for t in self.args.topics:
                name = resolve_topic(names, t)
                if name is None:
                    raise ReplayError(f"topic {t!r} not in bag (has {sorted(names)})")
                wanted.add(name)
        types = {name: connections[name][0] for name in wanted}
        offers = {name: connections[name][1] for name in wanted}
        for bag_topic in sorted(types):
            out = self.args.remaps.get(bag_topic, bag_topic)
            out = self.node.resolve_topic_name(out)
            if self.lockstep and out == self.answer_topic:
                self.node.get_logger().info(f"not replaying {bag_topic}: it is the answer topic")
                continue
            track = _Track(bag_topic, out, types[bag_topic])
            track.publisher = self.node.create_publisher(
                import_message_type(track.msgtype), out, _publisher_qos(offers[bag_topic])
            )
            self.tracks[bag_topic] = track
        if not self.tracks:
            raise ReplayError("nothing to replay (no matching topics in the bag)")
        if self.lockstep:
            self._subscribe_answers()
        self._wait_for_subscribers()
        self._settle()

    def _spin_for(self, seconds: float) -> None:
        rclpy.spin_once(self.node, timeout_sec=max(0.0, seconds))

    def _subscribe_answers(self) -> None:
        deadline = time.monotonic() + self.args.wait_timeout
        while True:
            pubs = self.node.get_publishers_info_by_topic(self.answer_topic)
            if pubs:
                break
            if time.monotonic() > deadline:
                raise ReplayError(
                    f"lockstep: no publisher on {self.answer_topic} after "
                    f"{self.args.wait_timeout} s; is the node under test running?"
                )
            self._spin_for(0.05)
        qos = adapt_request_qos(p.qos_profile for p in pubs)
        self.node.create_subscription(
            import_message_type(pubs[0].topic_type), self.answer_topic,
            self._on_answer, qos, raw=True,
        )

    def _on_answer(self, _data: bytes) -> None:
        self.answers += 1

    def _wait_for_subscribers(self) -> None:
        if self.wait_subscribers <= 0:
            return
        deadline = time.monotonic() + self.args.wait_timeout
        while True:
            missing = [
                t.out_topic for t in self.tracks.values()
                if t.publisher.get_subscription_count() < self.wait_subscribers
            ]
            if not missing:
                break
            if time.monotonic() > deadline:
                raise ReplayError(
                    f"fewer than {self.wait_subscribers} subscriber(s) on {missing} after "
                    f"{self.args.wait_timeout} s"
                )
            self._spin_for(0.05)

    def _settle(self) -> None:
        """Spin for ``--delay`` s: a publisher that sees a subscription may still be
        unknown to that subscription, which then drops the first samples (they are
        only repaired at the next reliable heartbeat, 3 s later with Fast DDS).
        """
        end = time.monotonic() + max(0.0, self.args.delay)
        while time.monotonic() < end and self.stop_signal is None:
            self._spin_for(end - time.monotonic())

    # ------------------------------------------------------------------- play
    def _messages(self) -> Iterator[tuple[_Track, int, bytes]]:
        for conn, ts, raw in iter_raw(self.args.bag, list(self.tracks)):
            track = self.tracks.get(conn.topic)
            if track is not None:
                yield track, ts, raw

    def _steps(self) -> Iterator[list[tuple[_Track, int, bytes]]]:
        """Group consecutive messages of equal sample time (lockstep steps)."""
        step: list[tuple[_Track, int, bytes]] = []
        key: float | None = None
        for item in self._messages():
            t = _sample_time(item[0].msgtype, item[2])
            if step and (t is None or t != key):
                yield step
                step = []
            step.append(item)
            key = t
        if step:
            yield step

    def _wait_until(self, due: float) -> None:
        while self.stop_signal is None:
            remaining = due - time.monotonic()
            if remaining <= 0:
                return
            if self.lockstep:
                self._spin_for(min(remaining, 0.01))
            else:
                time.sleep(min(remaining, 0.1))

    def play(self) -> None:
        """Publish everything; raise :class:`LockstepTimeout` on a missing answer."""
        start = time.monotonic()
        try:
            self._play(start)
        finally:
            self.play_seconds = time.monotonic() - start

    def _play(self, start: float) -> None:
        t0: int | None = None
        for step in self._steps() if self.lockstep else ([m] for m in self._messages()):
            if self.stop_signal is not None:
                return
            ts = step[0][1]
            t0 = ts if t0 is None else t0
            if self.rate > 0:
                self._wait_until(start + (ts - t0) * 1e-9 / self.rate)
            before = self.answers
            for track, _, raw in step:
                track.publisher.publish(raw)
                track.sent += 1
            self.steps += 1
            if self.lockstep:
                self._await_answer(before, step)

    def _await_answer(self, before: int, step: list[tuple[_Track, int, bytes]]) -> None:
        deadline = time.monotonic() + self.args.lockstep_timeout
        while self.answers <= before:
            if self.stop_signal is not None:
                return
            if time.monotonic() > deadline:
                t = _sample_time(step[0][0].msgtype, step[0][2])
                where = f"sample time t={t}" if t is not None else f"stamp {step[0][1]} ns"
                raise LockstepTimeout(
                    f"lockstep: no message on {self.answer_topic} within "
                    f"{self.args.lockstep_timeout} s after step {self.steps} ({where}, "
                    f"topics {[m[0].out_topic for m in step]})"
                )
            self._spin_for(0.005)

    def finish(self, timeout: float = 10.0) -> None:
        """Wait until reliable subscribers acknowledged everything."""
        for track in self.tracks.values():
            track.publisher.wait_for_all_acked(Duration(seconds=timeout))

    def summary(self) -> str:
        """Return one summary line."""
        parts = " ".join(
            f"{t.bag_topic}{'->' + t.out_topic if t.out_topic != t.bag_topic else ''}={t.sent}"
            for t in self.tracks.values()
        )
        line = f"pt-replay: published {parts}"
        if self.lockstep:
            line += f" in {self.steps} steps, {self.answers} answers on {self.answer_topic}"
        return line + f" ({self.play_seconds:.3f} s)"


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``pt-replay``; return the exit code."""
    own, ros = split_ros_args(sys.argv[1:] if argv is None else argv)
    args = parse_args(own)
    rclpy.init(args=["pt-replay", *ros], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("pt_replay")
    replayer = Replayer(node, args)

    def on_signal(signum: int, _frame: Any) -> None:
        replayer.stop_signal = signum

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    code = 0
    try:
        replayer.setup()
        replayer.play()
        replayer.finish()
        print(replayer.summary(), flush=True)
    except LockstepTimeout as exc:
        print(f"pt-replay: error: {exc}", file=sys.stderr, flush=True)
        print(replayer.summary(), flush=True)
        code = 3
    except (ReplayError, OSError, ValueError, ImportError, AttributeError) as exc:
        print(f"pt-replay: error: {exc}", file=sys.stderr, flush=True)
        code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())

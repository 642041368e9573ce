"""Test helper process: count Float64MultiArray messages, optionally echo them.

Usage::

    python _subscriber.py --topic state --topic control [--expect N] [--idle S]
    python _subscriber.py --topic state --echo-to control [--answers K]

Records ``(topic, data)`` of every message (reliable, depth 1000). With
``--echo-to OUT`` every message on the first topic is answered on ``OUT``
with ``[t, -x1]`` labelled ``t,u`` (only the first ``--answers`` K messages
when given, to provoke a lockstep timeout). The process ends when ``--expect``
messages have arrived, when ``--idle`` seconds passed without a message
after the first one, on SIGINT/SIGTERM, or after ``--timeout`` s; it then
prints one JSON line with the counts, the data per topic and the monotonic
receive times.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64MultiArray

from pt_ros_common.messages import make_array


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--topic", action="append", required=True)
    parser.add_argument("--expect", type=int, default=0)
    parser.add_argument("--idle", type=float, default=0.0)
    parser.add_argument("--timeout", type=float, default=25.0)
    parser.add_argument("--echo-to", default=None)
    parser.add_argument("--answers", type=int, default=-1)
    args = parser.parse_args()

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = {"sig": None}
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda signum, _f: stop.__setitem__("sig", signum))
    node = rclpy.create_node("test_subscriber")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    data: dict[str, list[list[float]]] = {}
    recv: dict[str, list[float]] = {}
    labels: dict[str, str] = {}
    echo_pub = node.create_publisher(Float64MultiArray, args.echo_to, qos) if args.echo_to else None
    echoed = [0]
    last = [0.0]

    def callback(topic: str, msg: Float64MultiArray) -> None:
        data.setdefault(topic, []).append(list(msg.data))
        recv.setdefault(topic, []).append(time.monotonic())
        labels[topic] = msg.layout.dim[0].label if msg.layout.dim else ""
        last[0] = time.monotonic()
        if echo_pub is not None and topic == args.topic[0]:
            if args.answers < 0 or echoed[0] < args.answers:
                echo_pub.publish(make_array(msg.data[0], [-msg.data[1]], ["t", "u"]))
                echoed[0] += 1

    for topic in args.topic:
        node.create_subscription(
            Float64MultiArray, topic, lambda m, t=topic: callback(t, m), qos
        )
    end = time.monotonic() + args.timeout
    while stop["sig"] is None and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.01)
        total = sum(len(v) for v in data.values())
        if args.expect and total >= args.expect:
            break
        if args.idle and last[0] and time.monotonic() - last[0] > args.idle:
            break
    if echo_pub is not None:
        echo_pub.wait_for_all_acked(rclpy.duration.Duration(seconds=2.0))
    print(json.dumps({
        "counts": {t: len(v) for t, v in data.items()},
        "data": data,
        "recv": recv,
        "labels": labels,
        "echoed": echoed[0],
    }), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Test helper process: publish pt_control Float64MultiArray topics at a fixed rate.

Usage::

    python _publisher.py --topic state:3 --topic control:1 --rate 1000 --count 2000

``name:n`` publishes ``n`` values after the sample time, labelled
``t,x1..xn`` (``t,u`` for ``control``). Sample ``i`` has ``t = i / rate``
and value ``k`` (1-based) equal to ``sign * (10 * i + k)`` with sign -1 for
``control``: exact in binary, so a test can compare values bit for bit.

The publishers are reliable, keep-last depth 1000. The process waits until
every topic has ``--wait-subs`` matched subscriptions, publishes, waits for
all acknowledgements, and prints one JSON line: messages sent per topic, the
live type hash per topic (``get_publishers_info_by_topic``), wall-clock ns
of the first and last publish.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from pt_ros_common.messages import field_labels, make_array


def values_of(topic: str, i: int, n: int) -> list[float]:
    """Return the values of sample ``i`` of ``topic`` (``n`` of them)."""
    sign = -1.0 if topic.endswith("control") else 1.0
    return [sign * (10.0 * i + k) for k in range(1, n + 1)]


def labels_of(topic: str, n: int) -> list[str]:
    """Return the layout labels of ``topic``."""
    if topic.endswith("control"):
        return ["t", "u"]
    return field_labels("x", n)


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--topic", action="append", required=True)
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--count", type=int, default=2000)
    parser.add_argument("--wait-subs", type=int, default=1)
    parser.add_argument("--wait-timeout", type=float, default=15.0)
    args = parser.parse_args()

    rclpy.init()
    node = rclpy.create_node("test_publisher")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pubs = []
    for spec in args.topic:
        name, n = spec.split(":")
        pubs.append((name, int(n), node.create_publisher(Float64MultiArray, name, qos)))

    deadline = time.monotonic() + args.wait_timeout
    while any(p.get_subscription_count() < args.wait_subs for _, _, p in pubs):
        if time.monotonic() > deadline:
            print(json.dumps({"error": "no subscribers"}), flush=True)
            return 2
        rclpy.spin_once(node, timeout_sec=0.02)
    time.sleep(0.2)  # let the matching settle on both sides

    dt = 1.0 / args.rate
    start = time.monotonic()
    first_ns = time.time_ns()
    for i in range(args.count):
        due = start + i * dt
        now = time.monotonic()
        if due > now:
            time.sleep(due - now)
        for name, n, pub in pubs:
            pub.publish(make_array(i * dt, values_of(name, i, n), labels_of(name, n)))
    last_ns = time.time_ns()
    elapsed = time.monotonic() - start
    for _, _, pub in pubs:
        pub.wait_for_all_acked(rclpy.duration.Duration(seconds=5.0))

    hashes = {}
    for name, _, _ in pubs:
        infos = node.get_publishers_info_by_topic(node.resolve_topic_name(name))
        hashes[node.resolve_topic_name(name)] = str(infos[0].topic_type_hash) if infos else ""
    print(json.dumps({
        "sent": {node.resolve_topic_name(name): args.count for name, _, _ in pubs},
        "type_hash": hashes,
        "first_wall_ns": first_ns,
        "last_wall_ns": last_ns,
        "elapsed_s": elapsed,
    }), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""A lossy link for the fault tests: republish one topic on another, dropping every k-th message.

    python tests/lossy_relay.py --in state --out state_lossy --drop-every 10 \\
        --reliability best_effort

Messages are relayed as serialized bytes (no deserialisation), in order; message number
``i`` (1-based, counting every message received, retransmissions included) is dropped when
``i % drop_every == 0``.  On SIGINT (rclpy's handler) it prints ``relay: received R forwarded F
dropped D``.  Run it on the test's ROS domain (``ros_harness.start_process``) and remap the
consumer onto the output topic (``controller_node --ros-args -r state:=state_lossy``).
"""

from __future__ import annotations

import argparse
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray


class LossyRelay(Node):
    """Relays ``src`` to ``dst`` and drops every ``drop_every``-th message."""

    def __init__(self, src: str, dst: str, drop_every: int, reliability: str) -> None:
        super().__init__("lossy_relay")
        rel = (ReliabilityPolicy.BEST_EFFORT if reliability == "best_effort"
               else ReliabilityPolicy.RELIABLE)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=rel,
                         durability=DurabilityPolicy.VOLATILE)
        self.drop_every = drop_every
        self.received = self.forwarded = self.dropped = 0
        self.pub = self.create_publisher(Float64MultiArray, dst, qos)
        self.create_subscription(Float64MultiArray, src, self._relay, qos, raw=True)
        self.get_logger().info(f"relaying {src} -> {dst}, dropping every {drop_every}-th "
                               f"message ({reliability})")

    def _relay(self, raw: bytes) -> None:
        self.received += 1
        if self.drop_every > 0 and self.received % self.drop_every == 0:
            self.dropped += 1
            return
        self.pub.publish(raw)
        self.forwarded += 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--in", dest="src", default="state")
    ap.add_argument("--out", dest="dst", default="state_lossy")
    ap.add_argument("--drop-every", type=int, default=10)
    ap.add_argument("--reliability", choices=("reliable", "best_effort"), default="best_effort")
    args = ap.parse_args(argv)
    rclpy.init()
    node = LossyRelay(args.src, args.dst, args.drop_every, args.reliability)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        print(f"relay: received {node.received} forwarded {node.forwarded} dropped "
              f"{node.dropped}", flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Bare rclpy ping-pong of a pt_control-sized Float64MultiArray between two processes.

    python benchmarks/_pingpong.py pong [--executor events|single_threaded]
    python benchmarks/_pingpong.py ping --seconds 5   # prints round trips per second (JSON)

The middleware's limit on this machine, against which the lockstep loop is compared.
"""

import argparse
import json
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout


def _msg(t: float) -> Float64MultiArray:
    dim = MultiArrayDimension(label="t,x1,x2,x3", size=4, stride=4)
    return Float64MultiArray(layout=MultiArrayLayout(dim=[dim]), data=[t, 1.0, 2.0, 3.0])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("role", choices=("ping", "pong"))
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--executor", choices=("events", "single_threaded"), default="single_threaded")
    ap.add_argument("--reliability", choices=("reliable", "best_effort"), default="reliable")
    a = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node(a.role)
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT
                     if a.reliability == "best_effort" else ReliabilityPolicy.RELIABLE)
    ex = EventsExecutor() if a.executor == "events" else SingleThreadedExecutor()
    ex.add_node(node)
    if a.role == "pong":
        pub = node.create_publisher(Float64MultiArray, "pong", qos)
        node.create_subscription(Float64MultiArray, "ping", pub.publish, qos)
        try:
            while rclpy.ok():
                # a spin_once loop: EventsExecutor.spin() delivered no callbacks here
                ex.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
            pass
        return
    pub = node.create_publisher(Float64MultiArray, "ping", qos)
    state = {"n": 0, "lat": [], "sent": 0.0, "resent": 0}

    def send() -> None:
        state["sent"] = time.perf_counter()
        pub.publish(_msg(state["sent"]))

    def on_pong(msg: Float64MultiArray) -> None:
        state["lat"].append(time.perf_counter() - msg.data[0])
        state["n"] += 1
        send()

    node.create_subscription(Float64MultiArray, "pong", on_pong, qos)
    while pub.get_subscription_count() == 0 or node.count_publishers("pong") == 0:
        ex.spin_once(timeout_sec=0.05)
    time.sleep(1.0)
    for _ in range(20):  # warm-up until the first answers come (a lost first ping is re-sent)
        send()
        end = time.perf_counter() + 0.5
        while state["n"] == 0 and time.perf_counter() < end:
            ex.spin_once(timeout_sec=0.05)
        if state["n"]:
            break
    state["n"], state["lat"] = 0, []
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < a.seconds:
        ex.spin_once(timeout_sec=0.02)
        if time.perf_counter() - state["sent"] > 0.05:   # best effort: a ping or pong was lost
            state["resent"] += 1
            send()
    el = time.perf_counter() - t0
    lat = sorted(state["lat"])
    print(json.dumps({"round_trips_per_s": state["n"] / el,
                      "rtt_p50_us": lat[len(lat) // 2] * 1e6 if lat else None,
                      "rtt_p99_us": lat[int(len(lat) * 0.99)] * 1e6 if lat else None,
                      "resent_after_50ms": state["resent"]}))


if __name__ == "__main__":
    main()

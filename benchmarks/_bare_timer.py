"""A bare rclpy node with one wall-clock timer: the timer jitter floor of this machine.

    python benchmarks/_bare_timer.py --rate 1000 --seconds 15 [--priority 50]

Prints one JSON object: the same statistics as the plant's ``timer.*``
diagnostics (pt_ros_common.health.TimerStats), for a timer that does nothing,
spun the way the nodes spin (EventsExecutor, spin_once loop).
"""

import argparse
import json
import time

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.experimental import EventsExecutor

from pt_ros_common.health import TimerStats
from pt_ros_common.realtime import set_fifo_priority


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--priority", type=int, default=0)
    a = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("bare_timer")
    stats = TimerStats(1.0 / a.rate)
    node.create_timer(1.0 / a.rate, lambda: stats.tick(time.monotonic()),
                      clock=Clock(clock_type=ClockType.STEADY_TIME))
    ex = EventsExecutor()
    ex.add_node(node)
    error = set_fifo_priority(a.priority)[1] if a.priority > 0 else None
    end = time.monotonic() + a.seconds
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.1)
    out = stats.summary()
    out["missed_fraction"] = out["missed_periods"] / out["ticks"]
    out["priority_error"] = error
    print(json.dumps(out))


if __name__ == "__main__":
    main()

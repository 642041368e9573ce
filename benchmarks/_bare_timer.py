"""A bare timer that does nothing: the timer jitter floor of this machine.

    python benchmarks/_bare_timer.py --rate 1000 --seconds 15 [--priority 50]
        [--clock rclpy|abstime|relative|event]

``rclpy`` (default): a bare rclpy node with one wall-clock timer, spun the way the nodes
spin their executor (EventsExecutor, spin_once loop).  The others: a
:class:`pt_ros_common.realtime.DeadlineClock` with that sleeper on a thread of its own (no
ROS at all), the alternatives of the plant's clock.  Prints one JSON object: the same
statistics as the plant's ``timer.*`` diagnostics (pt_ros_common.health.TimerStats).
"""

import argparse
import json
import time

from pt_ros_common.health import TimerStats
from pt_ros_common.realtime import DeadlineClock, set_fifo_priority


def _rclpy_timer(a, stats: TimerStats):
    import rclpy
    from rclpy.clock import Clock, ClockType
    from rclpy.experimental import EventsExecutor
    rclpy.init()
    node = rclpy.create_node("bare_timer")
    node.create_timer(1.0 / a.rate, lambda: stats.tick(time.monotonic()),
                      clock=Clock(clock_type=ClockType.STEADY_TIME))
    ex = EventsExecutor()
    ex.add_node(node)
    error = set_fifo_priority(a.priority)[1] if a.priority > 0 else None
    end = time.monotonic() + a.seconds
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.1)
    return error


def _deadline_clock(a, stats: TimerStats):
    clock = DeadlineClock(1.0 / a.rate, lambda k, now: stats.tick(now), priority=a.priority,
                          sleeper=a.clock)
    clock.start()
    time.sleep(a.seconds)
    clock.stop()
    return clock.priority_error


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--priority", type=int, default=0)
    ap.add_argument("--clock", choices=("rclpy", "abstime", "relative", "event"),
                    default="rclpy")
    a = ap.parse_args()
    stats = TimerStats(1.0 / a.rate)
    error = (_rclpy_timer if a.clock == "rclpy" else _deadline_clock)(a, stats)
    out = stats.summary()
    out["missed_fraction"] = out["missed_periods"] / out["ticks"]
    out["priority_error"] = error
    out["clock"] = a.clock
    print(json.dumps(out))


if __name__ == "__main__":
    main()

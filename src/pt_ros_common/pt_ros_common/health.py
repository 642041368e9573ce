"""Input checking, counters and ``/diagnostics`` reporting shared by the nodes.

Every subscriber passes its messages through :meth:`Health.accept`, which
applies the wire convention (:func:`pt_ros_common.messages.parse_array`) and
the sample-time rules; a rejected message is counted by cause, logged at most
once every few seconds per cause, reported on ``/diagnostics``, and never
reaches an integrator or a control law.
"""

from __future__ import annotations

import time
from collections import deque
from typing import Callable, Optional, Sequence

import numpy as np

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from .messages import MalformedMessage, parse_array
from .qos import STATUS_QOS

__all__ = ["Health", "TimerStats"]

LOG_EVERY_S = 5.0


class Health:
    """Counters, throttled warnings and the node's ``/diagnostics`` status.

    Parameters
    ----------
    node : rclpy.node.Node
        The owning node.
    values : callable
        Returns ``[(key, value), ...]`` to publish with each status (phase, mu, ...).
    """

    def __init__(self, node: Node, values: Callable[[], Sequence[tuple[str, str]]]) -> None:
        self._node = node
        self._values = values
        self.dropped: dict[str, int] = {}
        self.events: dict[str, int] = {}
        self._last_log: dict[str, float] = {}
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", STATUS_QOS)
        self.level = DiagnosticStatus.OK
        self.message = "running"

    def accept(self, msg: Float64MultiArray, labels: Sequence[str], topic: str,
               last_t: Optional[float] = None) -> Optional[tuple[float, list[float]]]:
        """``(t, values)`` of a valid message, or None after counting why it was dropped.

        A sample time equal to ``last_t`` is returned (retransmission; the caller
        decides), an earlier one is dropped as ``"time_backwards"`` unless it is 0
        (a new episode started upstream).
        """
        try:
            t, vals = parse_array(msg, labels)
        except MalformedMessage as exc:
            self.drop(f"{topic}:{exc.cause}", str(exc))
            return None
        if last_t is not None and t < last_t and t != 0.0:
            self.drop(f"{topic}:time_backwards", f"sample time {t} after {last_t}")
            return None
        return t, vals

    def drop(self, cause: str, detail: str) -> None:
        """Count a rejected message and warn (throttled per cause)."""
        self.dropped[cause] = self.dropped.get(cause, 0) + 1
        self._warn(cause, f"dropped message ({cause}): {detail} "
                          f"[{self.dropped[cause]} so far]")

    def event(self, name: str, detail: str) -> None:
        """Count a notable event (reset, saturation, staleness) and log it (throttled)."""
        self.events[name] = self.events.get(name, 0) + 1
        self._warn(name, f"{name}: {detail} [{self.events[name]} so far]", warn=False)

    def _warn(self, key: str, text: str, warn: bool = True) -> None:
        now = time.monotonic()
        if now - self._last_log.get(key, -1e9) >= LOG_EVERY_S:
            self._last_log[key] = now
            # one call site per severity: rclpy raises ValueError ("Logger severity cannot be
            # changed between calls") when the same line logs at two severities
            if warn:
                self._node.get_logger().warning(text)
            else:
                self._node.get_logger().info(text)

    def set_state(self, level: bytes, message: str) -> None:
        """Set the level and message of the next /diagnostics status."""
        self.level = level
        self.message = message

    def publish(self) -> None:
        """Publish one DiagnosticStatus of this node on /diagnostics."""
        st = DiagnosticStatus()
        st.name = f"pt_control: {self._node.get_fully_qualified_name()}"
        st.hardware_id = "pt_control"
        level = self.level
        message = self.message
        if self.dropped and level == DiagnosticStatus.OK:
            level = DiagnosticStatus.WARN
            message += f"; dropped {sum(self.dropped.values())} malformed input(s)"
        st.level = level
        st.message = message
        kv = [KeyValue(key=k, value=str(v)) for k, v in self._values()]
        kv += [KeyValue(key=f"dropped.{k}", value=str(v)) for k, v in sorted(self.dropped.items())]
        kv += [KeyValue(key=f"events.{k}", value=str(v)) for k, v in sorted(self.events.items())]
        st.values = kv
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(arr)


class TimerStats:
    """Period statistics of a fixed-rate timer (real-time mode), for /diagnostics.

    Parameters
    ----------
    period : float
        Nominal period (s).
    keep : int
        Number of most recent intervals kept.
    """

    def __init__(self, period: float, keep: int) -> None:
        self.period = period
        self.intervals: deque = deque(maxlen=max(keep, 10))
        self.last: Optional[float] = None
        self.ticks = 0

    def tick(self, now: float) -> None:
        """Record a timer callback at monotonic time ``now``."""
        if self.last is not None:
            self.intervals.append(now - self.last)
        self.last = now
        self.ticks += 1

    def summary(self) -> dict:
        """Jitter |interval - period| p50/p99/max (ms) and missed periods (> 1.5 periods)."""
        if not self.intervals:
            return {}
        iv = np.asarray(self.intervals)
        jit = np.abs(iv - self.period) * 1e3
        return {"ticks": self.ticks, "jitter_p50_ms": float(np.percentile(jit, 50)),
                "jitter_p99_ms": float(np.percentile(jit, 99)), "jitter_max_ms": float(jit.max()),
                "missed_periods": int(np.sum(np.floor(iv / self.period + 0.5) - 1)),
                "mean_period_ms": float(iv.mean() * 1e3)}

    def values(self) -> list[tuple[str, str]]:
        """``(key, value)`` pairs for a DiagnosticStatus."""
        return [(f"timer.{k}", f"{v:.6g}" if isinstance(v, float) else str(v))
                for k, v in self.summary().items()]

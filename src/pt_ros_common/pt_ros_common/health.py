"""Input checking, counters and ``/diagnostics`` reporting shared by the nodes.

Every subscriber passes its messages through :meth:`Health.accept`, which
applies the wire convention (:func:`pt_ros_common.messages.parse_array`) and
the sample-time rules; a rejected message is counted by cause, logged at most
once every few seconds per cause, reported on ``/diagnostics``, and never
reaches an integrator or a control law.  Its counters and state may be changed from any
thread (a node's clock thread beside the executor's).
"""

from __future__ import annotations

import os
import threading
import time
from array import array
from typing import Callable, Optional, Sequence

import numpy as np

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from .dds_profile import ENV as DDS_PROFILE_ENV
from .messages import MalformedMessage, parse_array
from .qos import STATUS_QOS

__all__ = ["Health", "TimerStats", "DurationHistogram"]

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
        self.alarms: dict[str, str] = {}
        self._lock = threading.Lock()   # counters, level and message are changed by any thread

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
        with self._lock:
            count = self.dropped[cause] = self.dropped.get(cause, 0) + 1
        self._warn(cause, f"dropped message ({cause}): {detail} [{count} so far]")

    def event(self, name: str, detail: str) -> None:
        """Count a notable event (reset, saturation, staleness) and log it (throttled)."""
        with self._lock:
            count = self.events[name] = self.events.get(name, 0) + 1
        self._warn(name, f"{name}: {detail} [{count} so far]", warn=False)

    def _warn(self, key: str, text: str, warn: bool = True) -> None:
        now = time.monotonic()
        with self._lock:
            due = now - self._last_log.get(key, -1e9) >= LOG_EVERY_S
            if due:
                self._last_log[key] = now
        if due:
            # one call site per severity: rclpy raises ValueError ("Logger severity cannot be
            # changed between calls") when the same line logs at two severities
            if warn:
                self._node.get_logger().warning(text)
            else:
                self._node.get_logger().info(text)

    def set_state(self, level: bytes, message: str) -> None:
        """Set the level and message of the next /diagnostics status."""
        with self._lock:
            self.level = level
            self.message = message

    def alarm(self, key: str, text: str) -> None:
        """Raise an ERROR that no :meth:`set_state` hides, until :meth:`clear` (an intruder)."""
        with self._lock:
            self.alarms[key] = text

    def clear(self, key: str) -> None:
        """Drop the alarm ``key`` (if raised)."""
        with self._lock:
            self.alarms.pop(key, None)

    def publish(self) -> None:
        """Publish one DiagnosticStatus of this node on /diagnostics."""
        st = DiagnosticStatus()
        st.name = f"pt_control: {self._node.get_fully_qualified_name()}"
        st.hardware_id = "pt_control"
        with self._lock:   # one consistent copy; the node's values are taken outside it
            level, message = self.level, self.message
            alarms = list(self.alarms.values())
            dropped = sorted(self.dropped.items())
            events = sorted(self.events.items())
        if alarms:
            level = DiagnosticStatus.ERROR
            message = "; ".join(alarms) + f" (state: {message})"
        elif dropped and level == DiagnosticStatus.OK:
            level = DiagnosticStatus.WARN
            message += f"; dropped {sum(v for _, v in dropped)} malformed input(s)"
        st.level = level
        st.message = message
        kv = [KeyValue(key=k, value=str(v)) for k, v in self._values()]
        kv.append(KeyValue(key="dds.profiles_file", value=os.environ.get(DDS_PROFILE_ENV, "")))
        kv += [KeyValue(key=f"dropped.{k}", value=str(v)) for k, v in dropped]
        kv += [KeyValue(key=f"events.{k}", value=str(v)) for k, v in events]
        st.values = kv
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(arr)


class DurationHistogram:
    """Durations binned at 1 us up to 20 ms: O(1) to add, O(bins) to summarise.

    Percentiles are upper bounds exact to 1 us (bin upper edges); a
    percentile that falls beyond 20 ms is reported as the exact maximum.
    """

    BIN_S = 1e-6
    BINS = 20000

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget every value."""
        self.count = 0
        self.max = 0.0
        self._hist = array("q", bytes(8 * self.BINS))

    def add(self, seconds: float) -> None:
        """Record one duration (s, >= 0)."""
        self.count += 1
        if seconds > self.max:
            self.max = seconds
        i = int(seconds / self.BIN_S)
        self._hist[i if i < self.BINS else self.BINS - 1] += 1

    def percentiles_ms(self, *qs: float) -> list[float]:
        """Upper bounds (ms) of the q-quantiles, q in (0, 1]; empty histogram: NaN."""
        if not self.count:
            return [float("nan")] * len(qs)
        cum = np.cumsum(np.frombuffer(self._hist, dtype=np.int64))
        out = []
        for q in qs:
            i = int(np.searchsorted(cum, q * cum[-1]))
            edge = self.max if i >= self.BINS - 1 else min((i + 1) * self.BIN_S, self.max)
            out.append(edge * 1e3)
        return out

    def summary_ms(self) -> dict[str, float]:
        """``{"p50_ms", "p99_ms", "max_ms"}`` (empty histogram: NaN percentiles, max 0)."""
        p50, p99 = self.percentiles_ms(0.5, 0.99)
        return {"p50_ms": p50, "p99_ms": p99, "max_ms": self.max * 1e3}


class TimerStats:
    """Period statistics of a fixed-rate timer (real-time mode), for /diagnostics.

    Jitter is |interval - period|, kept in a :class:`DurationHistogram`, so a
    tick costs O(1) and a report O(bins): reporting at 1 Hz never delays the
    timer it measures (percentiles of a list of the last intervals, computed in
    the timer's own thread, cost it periods at 1 kHz: docs/BENCHMARKS.md).

    Parameters
    ----------
    period : float
        Nominal period (s).
    """

    def __init__(self, period: float) -> None:
        self.period = period
        self.jitter = DurationHistogram()
        self.reset()

    def reset(self) -> None:
        """Forget every tick (a new episode)."""
        self.first: Optional[float] = None
        self.last: Optional[float] = None
        self.ticks = 0
        self.missed = 0
        self.jitter.reset()

    def tick(self, now: float) -> None:
        """Record a timer callback at monotonic time ``now``."""
        last = self.last
        self.last = now
        self.ticks += 1
        if last is None:
            self.first = now
            return
        interval = now - last
        self.jitter.add(abs(interval - self.period))
        late = int(interval / self.period + 0.5) - 1   # whole periods skipped
        if late > 0:
            self.missed += late

    def summary(self) -> dict:
        """Jitter p50/p99/max (ms), missed periods (an interval of ~m periods misses m - 1)."""
        if self.ticks < 2:
            return {}
        jitter = {f"jitter_{k}": v for k, v in self.jitter.summary_ms().items()}
        return {"ticks": self.ticks, **jitter, "missed_periods": self.missed,
                "mean_period_ms": (self.last - self.first) / (self.ticks - 1) * 1e3}

    def values(self) -> list[tuple[str, str]]:
        """``(key, value)`` pairs for a DiagnosticStatus."""
        return [(f"timer.{k}", f"{v:.6g}" if isinstance(v, float) else str(v))
                for k, v in self.summary().items()]

"""``plant_node``: a canonical-form plant (eq. 1) simulated between samples.

Publishes ``state`` ("t,x1..xn"), ``output`` ("t,y"), ``/clock`` (the sample
time, for ``use_sim_time``), ``~/status`` ("t,k,done,u") and
``/diagnostics``; subscribes ``control`` ("t,u"); ``~/reset``
(std_srvs/Trigger) restarts the episode at t = 0 from ``x0``.

Sample k is taken at t_k = k / rate_hz; between samples the plant is
integrated with the held control by :meth:`pt_core.plant.CanonicalPlant.step`,
the very call of pt_core's sampled-data simulation.

``/diagnostics`` also reports the loop latency (``latency.*``: from
publishing sample k to the arrival of the first control stamped t_k) and,
in real time, the timer's period jitter and missed periods (``timer.*``).

Lockstep (``lockstep: true``): sample k is published, and the plant advances
only when the control stamped t_k arrives; if none comes within
``lockstep_timeout`` (wall clock) the sample is published again.  The loop is
then deterministic under any CPU load.  Real time: a wall-clock ``rate_hz``
timer advances the plant with the latest control received.
"""

from __future__ import annotations

import math
import time
from typing import Optional

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.time import Time
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from pt_core.config import build_plant
from pt_core.simulate import sample_index, sample_time
from pt_ros_common.health import DurationHistogram, Health, TimerStats
from pt_ros_common.messages import ArrayPublisher, field_labels
from pt_ros_common.node_main import run_node
from pt_ros_common.parameters import NODE_OPTIONS, NodeParameters
from pt_ros_common.qos import DATA_QOS, STATUS_QOS, data_qos

STATUS_LABELS = ["t", "k", "done", "u", "stale"]
SENT_RING = 256   # publish times of the last samples, for the loop latency


class PlantNode(Node):
    """Simulates the plant and publishes its samples."""

    def __init__(self) -> None:
        super().__init__("plant", **NODE_OPTIONS)
        self.params = NodeParameters(self, "plant", build_plant, self._on_params)
        self.params.configure()
        v = self.params.values
        self.plant, self.x0 = self.params.built
        self.rate = v["rate_hz"]
        self.dt = 1.0 / self.rate
        self.lockstep = v["lockstep"]
        self.n = v["order"]
        self.state_labels = field_labels("x", self.n)
        self.health = Health(self, self._diag_values)
        qos = data_qos(self.params.deployment["qos.reliability"])
        self.pub_state = ArrayPublisher(self, "state", self.state_labels, qos)
        self.pub_output = ArrayPublisher(self, "output", ["t", "y"], qos)
        self.pub_status = ArrayPublisher(self, "~/status", STATUS_LABELS, STATUS_QOS)
        self.pub_clock = (self.create_publisher(ClockMsg, "/clock", DATA_QOS)
                          if v["publish_clock"] else None)
        self.create_subscription(Float64MultiArray, "control", self._on_control, qos)
        self.create_service(Trigger, "~/reset", self._on_reset)
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self.health.publish, clock=wall)
        self.armed = v["autostart"]
        self.timing = TimerStats(self.dt)
        self.latency = DurationHistogram()
        self._start_episode()
        if self.lockstep:
            self.create_timer(min(0.02, v["lockstep_timeout"]), self._watchdog, clock=wall)
        else:
            self.create_timer(self.dt, self._tick, clock=wall)
        self.get_logger().info(f"n={self.n} rate={self.rate} Hz lockstep={self.lockstep} "
                               f"x0={self.x0.tolist()} duration={v['duration']}")

    # -- episode ---------------------------------------------------------------------
    def _start_episode(self) -> None:
        self.k = 0
        self.x = np.array(self.x0, dtype=float)
        self.u = 0.0
        self.u_received = 0.0
        self.last_control_rx = time.monotonic()
        self.stale = False
        self.timing.reset()
        self.latency.reset()
        self._sent: list = [(None, 0.0)] * SENT_RING   # (k, monotonic time of publishing k)
        self._answered = -1                             # last k whose first control came
        self.health.set_state(DiagnosticStatus.OK, "running")   # a new episode clears errors
        self.started = False
        self.done = False
        self.last_publish = -1e9
        self.output_first = False
        duration = self.params.values["duration"]
        self.last_k: Optional[int] = sample_index(duration, self.rate) if duration > 0 else None

    def _on_params(self, values: dict, built) -> None:
        # x0, disturbance and noise apply from the next episode; substeps at once
        self.plant, self.x0 = built

    def _on_reset(self, request, response):
        self.armed = True
        self._start_episode()
        self.health.event("reset", "episode restarted at t = 0 (service)")
        if self.lockstep:
            self._watchdog()
        response.success = True
        response.message = f"plant reset to x0 = {self.x0.tolist()}"
        return response

    # -- samples ---------------------------------------------------------------------
    @property
    def t(self) -> float:
        return sample_time(self.k, self.rate)

    def _publish_sample(self) -> None:
        t = self.t
        # the topic the loop waits for goes first (state, or output when only an observer
        # listens, see _ready): the others are then off the loop's critical path
        y = self.plant.output(self.x, self.k, t)
        x = self.x.tolist()
        self._sent[self.k % SENT_RING] = (self.k, time.monotonic())
        if self.output_first:
            self.pub_output.publish(t, [y])
            self.pub_state.publish(t, x)
        else:
            self.pub_state.publish(t, x)
            self.pub_output.publish(t, [y])
        if self.pub_clock is not None and self.pub_clock.get_subscription_count():
            self.pub_clock.publish(ClockMsg(clock=Time(nanoseconds=round(t * 1e9)).to_msg()))
        self.pub_status.publish(t, [float(self.k), float(self.done), self.u, float(self.stale)])
        self.last_publish = time.monotonic()

    def _advance(self, u: float) -> None:
        self.u = u
        x = self.plant.step(self.x, u, self.t, self.dt)
        if not all(map(math.isfinite, x.tolist())):
            # keep the last finite sample (never publish NaN/Inf) and stop the episode
            self.health.set_state(DiagnosticStatus.ERROR, f"state not finite after t = "
                                  f"{self.t} (u = {u}): episode stopped")
            self.health.event("state_not_finite", f"integration from t = {self.t} with u = {u}")
            self.done = True
            return
        self.x = x
        self.k += 1
        if self.last_k is not None and self.k >= self.last_k:
            self.done = True

    def _ready(self) -> bool:
        n_state = self.count_subscribers("state")
        self.output_first = n_state == 0   # output feedback only: an observer waits for y
        return self.count_publishers("control") > 0 and n_state + self.count_subscribers(
            "output") > 0

    def _watchdog(self) -> None:
        """Lockstep: start when a consumer is there, re-publish a sample nobody answered."""
        if not self.started:
            if not (self.armed and self._ready()):
                return
            self.started = True
            self._publish_sample()
            return
        timeout = self.params.values["lockstep_timeout"]
        if time.monotonic() - self.last_publish >= timeout:
            if not self.done:
                self.health.event("republish", f"no control for t = {self.t}; sample re-sent")
            self._publish_sample()

    def _tick(self) -> None:
        """Real time: publish sample k, then integrate to k + 1 with the latest control."""
        if not self.armed:
            return
        self.timing.tick(time.monotonic())
        self.started = True
        self._publish_sample()
        if not self.done:
            self._advance(self._held_control())

    def _held_control(self) -> float:
        """Real time: the latest control, or stale_control once it is too old."""
        v = self.params.values
        timeout = v["control_timeout"]
        if timeout > 0.0 and time.monotonic() - self.last_control_rx > timeout:
            if not self.stale:
                self.stale = True
                self.health.set_state(DiagnosticStatus.WARN, f"control older than {timeout} s:"
                                                             f" applying {v['stale_control']}")
            self.health.event("stale_control", f"no control for > {timeout} s "
                                               f"({v['stale_control']})")
            return self.u_received if v["stale_control"] == "hold" else 0.0
        if self.stale:
            self.stale = False
            self.health.set_state(DiagnosticStatus.OK, "running")
            self.health.event("control_fresh", "control fresh again")
        return self.u_received

    def _on_control(self, msg: Float64MultiArray) -> None:
        res = self.health.accept(msg, ["t", "u"], "control")
        if res is None:
            return
        t, (u,) = res
        self._note_latency(t)
        if not self.lockstep:
            self.u_received = u
            self.last_control_rx = time.monotonic()
            return
        if self.done or not self.started or t != self.t:
            return  # an answer to an earlier sample (retransmission), or after the end
        self._advance(u)
        self._publish_sample()

    def _note_latency(self, t: float) -> None:
        """Loop latency: publishing sample k to the first control stamped t_k arriving."""
        if not 0.0 <= t <= self.t:
            return   # from the future, or from before the episode: not an answer
        k = sample_index(t, self.rate)
        sent_k, sent = self._sent[k % SENT_RING]
        if sent_k == k and k > self._answered:
            self._answered = k
            self.latency.add(time.monotonic() - sent)

    def _diag_values(self):
        return [("t", self.t), ("k", self.k), ("done", self.done), ("u", self.u),
                ("norm_x", float(np.linalg.norm(self.x)))] + self.timing.values() + \
            self._latency_values()

    def _latency_values(self):
        if not self.latency.count:
            return []
        return [("latency.samples", self.latency.count)] + [
            (f"latency.{k}", f"{v:.6g}") for k, v in self.latency.summary_ms().items()]


def main(argv=None) -> int:
    """Run the plant node (``ros2 run pt_plant_sim plant_node``)."""
    return run_node(PlantNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())

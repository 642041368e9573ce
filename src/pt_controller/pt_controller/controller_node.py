"""``controller_node``: the control law of pt_core on a ROS 2 topic.

Subscribes ``state`` (or ``state_estimate`` when ``feedback: state_estimate``,
Theorem 2), publishes ``control`` ("t,u": the sample time of the input it was
computed from, and u), ``~/status`` ("t,phase,mu,u,u_raw,saturated,stale") and
``/diagnostics``; ``~/reset`` (std_srvs/Trigger) starts a new episode.

Lockstep (``lockstep: true``): one control per input sample, published from
the subscription callback, so the closed loop is deterministic.  Real time:
a ``rate_hz`` timer evaluates the law on the latest input.  The law is
evaluated at the input's sample time, so tp counts from the episode start
(t = 0 of the plant).  Parameter changes (``ros2 param set /controller
ntv.k 8.0``) are validated by pt_core and take effect at the next sample.

Lifecycle (:mod:`pt_ros_common.lifecycle`): ``configure`` builds the law
(only the selected law's parameters exist: ``law: ntv`` has no ``smc.*``);
``activate`` answers inputs; ``deactivate`` publishes u = 0 once, stamped
with the last input's sample time, and stops answering.
"""

from __future__ import annotations

from pt_ros_common import signals  # noqa: F401  first: SIGINT while importing is no traceback

import math  # noqa: E402
import time  # noqa: E402
from typing import Optional  # noqa: E402

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from pt_core.config import build_controller  # noqa: E402
from pt_core.schedule import PHASE_NAMES  # noqa: E402
from pt_ros_common.lifecycle import WALL, ManagedNode  # noqa: E402
from pt_ros_common.messages import field_labels  # noqa: E402
from pt_ros_common.node_main import run_node  # noqa: E402
from pt_ros_common.qos import STATUS_QOS, data_qos  # noqa: E402

STATUS_LABELS = ["t", "phase", "mu", "u", "u_raw", "saturated", "stale"]


class ControllerNode(ManagedNode):
    """Evaluates the configured pt_core law on each input sample."""

    def __init__(self) -> None:
        super().__init__("controller", "controller", build_controller)
        self.law = None
        self._timer = None
        self._clear()

    def _clear(self) -> None:
        self.last_t: Optional[float] = None
        self.last_input: Optional[tuple[float, list[float]]] = None
        self.last_out = None
        self.last_rx = 0.0
        self.stale = False

    # -- lifecycle ---------------------------------------------------------------------------
    def setup(self, built) -> None:
        v = self.params.values
        self.law = built
        self.lockstep = v["lockstep"]
        self.topic = v["feedback"]
        self.in_labels = field_labels("x" if self.topic == "state" else "xhat", v["order"])
        qos = data_qos(self.params.deployment["qos.reliability"])
        self.pub = self.managed_publisher("control", ["t", "u"], qos)
        self.status_pub = self.managed_publisher("~/status", STATUS_LABELS, STATUS_QOS,
                                                 watch=False)
        self.managed_input(self.topic, self._on_input, qos)
        self.managed("service", self.create_service(Trigger, "~/reset", self._on_reset))
        self._clear()
        self.get_logger().info(
            f"law={v['law']} feedback={self.topic} n={v['order']} tp={v['tp']} "
            f"lockstep={self.lockstep}")

    def start(self) -> None:
        if not self.lockstep:
            self._timer = self.create_timer(1.0 / self.params.values["rate_hz"], self._tick,
                                            clock=WALL)

    def stop(self) -> None:
        """u = 0 once (stamped with the last input's time), then silence."""
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        t = self.last_input[0] if self.last_input is not None else 0.0
        self.pub.publish(t, [0.0])
        self.status_pub.publish(t, [-1.0, 0.0, 0.0, 0.0, 0.0, float(self.stale)])
        self.health.event("deactivated", f"published u = 0 for t = {t}; not answering")

    def teardown(self) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        super().teardown()

    def on_params(self, values: dict, built) -> None:
        self.law = built  # used from the next sample on

    # -- inputs ----------------------------------------------------------------------------
    def _on_reset(self, request, response):
        self._clear()
        self.health.event("reset", "new episode (service)")
        response.success = True
        response.message = "controller reset: waiting for the first sample of a new episode"
        return response

    def _on_input(self, msg: Float64MultiArray) -> None:
        res = self.health.accept(msg, self.in_labels, self.topic, self.last_t)
        if res is None:
            return
        t, x = res
        if t == 0.0 and self.last_t not in (None, 0.0):
            self.health.event("new_episode", "input time restarted at 0")
        self.last_input = (t, x)
        self.last_rx = time.monotonic()
        if self.lockstep:
            self._evaluate(t, x)

    def _tick(self) -> None:
        """Real time: the law on the latest input, or the safe control when it is stale."""
        if self.last_input is None:
            return
        timeout = self.params.values["input_timeout"]
        if timeout > 0.0 and time.monotonic() - self.last_rx > timeout:
            self._publish_stale(self.last_input[0], timeout)
            return
        if self.stale:
            self.stale = False
            self.health.set_state(DiagnosticStatus.OK, "running")
            self.health.event("input_fresh", "input fresh again; law resumed")
        self._evaluate(*self.last_input)

    def _publish_stale(self, t: float, timeout: float) -> None:
        action = self.params.values["stale_action"]
        u = self.last_out.u if (action == "hold" and self.last_out is not None) else 0.0
        if not self.stale:
            self.stale = True
            self.health.set_state(DiagnosticStatus.WARN,
                                  f"input older than {timeout} s: publishing {action} u = {u}")
        self.health.event("stale_input", f"no {self.topic} for > {timeout} s; u = {u} ({action})")
        self.pub.publish(t, [u])
        self.status_pub.publish(t, [-1.0, 0.0, u, u, 0.0, 1.0])

    def _evaluate(self, t: float, x: list[float]) -> None:
        try:
            out = self.law.compute(t, x)
        except Exception as exc:  # a law must never take the node down
            self.health.drop(f"{self.topic}:law_error", repr(exc))
            return
        u = out.u
        if not (math.isfinite(u) and math.isfinite(out.u_raw) and math.isfinite(out.mu)):
            # the law overflowed (a huge but finite input): publish 0 and never NaN/Inf
            self.health.event("non_finite_u", f"law returned u = {u}, u_raw = {out.u_raw} at "
                                              f"t = {t}; publishing 0")
            u = 0.0
            out = out._replace(u=0.0, u_raw=0.0, mu=out.mu if math.isfinite(out.mu) else 0.0)
        if out.saturated:
            self.health.event("saturated", f"|u_raw| = {abs(out.u_raw):.6g} > u_max")
        self.last_t = t
        self.last_out = out
        self.pub.publish(t, [u])
        self.status_pub.publish(
            t, [float(out.phase), out.mu, u, out.u_raw, float(out.saturated), 0.0])

    def diagnostics(self):
        out = self.last_out
        return [("t", self.last_t), ("phase", PHASE_NAMES.get(out.phase) if out else None),
                ("input_stale", self.stale),
                ("mu", out.mu if out else None), ("u", out.u if out else None),
                ("law", self.params.values["law"])]


def main(argv=None) -> int:
    """Run the controller node (``ros2 run pt_controller controller_node``)."""
    return run_node(ControllerNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())

"""``observer_node``: the prescribed-time observer (Lemma 2) on ROS 2 topics.

Subscribes ``output`` ("t,y") and ``control`` ("t,u"), publishes
``state_estimate`` ("t,xhat1..xhatn", the estimate at the output's sample
time), ``~/status`` ("t,phase,g1") and ``/diagnostics``; ``~/reset``
(std_srvs/Trigger) restores ``xhat0``.  T counts from the episode start
(output time 0; an output stamped 0 after later ones starts a new episode).

Each new output y_k makes the observer integrate its model over
[t_{k-1}, t_k] with the control u_{k-1} applied over that interval and the
output between y_{k-1} and y_k (:meth:`PrescribedTimeObserver.step`, the
call of pt_core's sampled-data simulation).  Lockstep: it waits until the
control stamped t_{k-1} has arrived, so every run is identical.  Real time:
each output is integrated to on its arrival (the subscription keeps only the
newest output, so a late observer answers the present, not a backlog) with the
controls the plant held over that interval, as the plant reports them on
``applied_control`` (:class:`pt_core.predict.AppliedControls`); without a report
(a plant that does not publish it) with the newest control stamped a period
before the interval (a control acts from the tick after its sample at the
earliest), counted as ``events.no_applied_control``; a ``rate_hz`` timer reports
a stale control.
"""

from __future__ import annotations

from pt_ros_common import signals  # noqa: F401  first: SIGINT while importing is no traceback

import math  # noqa: E402
import time  # noqa: E402
from collections import deque  # noqa: E402
from typing import Optional  # noqa: E402

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from pt_core.config import build_observer  # noqa: E402
from pt_core.predict import AppliedControls, held_by_stamp, observe_over  # noqa: E402
from pt_ros_common.lifecycle import ManagedNode  # noqa: E402
from pt_ros_common.messages import field_labels  # noqa: E402
from pt_ros_common.node_main import run_node  # noqa: E402
from pt_ros_common.qos import STATUS_QOS, data_qos, input_qos  # noqa: E402

STATUS_LABELS = ["t", "phase", "g1"]
MAX_BUFFERED_CONTROLS = 1000


class ObserverNode(ManagedNode):
    """Integrates the observer between output samples and publishes the estimate."""

    def __init__(self) -> None:
        super().__init__("observer", "observer", build_observer)

    # -- lifecycle ---------------------------------------------------------------------------
    def setup(self, built) -> None:
        v = self.params.values
        self.obs = built
        self.lockstep = v["lockstep"]
        self.labels = field_labels("xhat", v["order"])
        qos = data_qos(self.params.deployment["qos.reliability"])
        self.pub = self.managed_publisher("state_estimate", self.labels, qos)
        self.status_pub = self.managed_publisher("~/status", STATUS_LABELS, STATUS_QOS,
                                                 watch=False)
        rt_qos = input_qos(self.params.deployment["qos.reliability"], self.lockstep)
        self.applied = None
        if not self.lockstep:   # before the output: a report is taken before its sample
            self.applied = AppliedControls(1.0 / v["rate_hz"])
            # the newest report only, like the inputs: a reliable reader that keeps them all
            # waits for a lost one to be resent (seconds, after a stall) before the next;
            # a report it skipped is covered by the next one (AppliedControls.over)
            self.managed_input("applied_control", self._on_applied, rt_qos)
        self.managed_input("output", self._on_output, rt_qos)
        self.managed_input("control", self._on_control, rt_qos)
        self.managed("service", self.create_service(Trigger, "~/reset", self._on_reset))
        self._new_episode()
        self.get_logger().info(f"n={v['order']} T={v['T']} m0={v['m0']} r={v['r']} "
                               f"lockstep={self.lockstep}")

    def start(self) -> None:
        if not self.lockstep:
            self.active_timer(1.0 / self.params.values["rate_hz"], self._tick)

    def _new_episode(self) -> None:
        self.obs.reset()
        self.xhat: list[float] = self.obs.xhat.tolist()   # the estimate at t_prev
        self.t_prev: Optional[float] = None
        self.y_prev = 0.0
        self.pending: Optional[tuple[float, float]] = None   # newest output not yet used
        self.controls: dict[float, float] = {}               # lockstep: u by sample time
        self.u_latest: Optional[float] = None                 # real time
        self.recent: deque = deque(maxlen=16)                 # real time: (stamp, u) received
        self.u_rx = time.monotonic()
        self.stale = False
        self.health.set_state(DiagnosticStatus.OK, "running")   # a new episode clears errors

    def on_params(self, values: dict, built) -> None:
        # gains change at the next sample; the estimate itself carries over
        xhat = self.obs.xhat.copy()
        self.obs = built
        self.obs.reset(xhat)  # keep the running estimate across a tuning change
        self.xhat = self.obs.xhat.tolist()
        self.health.event("parameters", "observer rebuilt, estimate kept")

    def _on_reset(self, request, response):
        self._new_episode()
        self.health.event("reset", "estimate reset to xhat0 (service)")
        response.success = True
        response.message = "observer reset to xhat0"
        return response

    def _on_output(self, msg: Float64MultiArray) -> None:
        res = self.health.accept(msg, ["t", "y"], "output", self.t_prev)
        if res is None:
            return
        t, (y,) = res
        if t == 0.0 and self.t_prev not in (None, 0.0):
            self.health.event("new_episode", "output time restarted at 0")
            self._new_episode()
        if self.t_prev is None:          # first sample of an episode: xhat0
            self.t_prev, self.y_prev = t, y
            self._publish(t)
            return
        if t == self.t_prev:             # retransmitted sample: same answer
            self._publish(t)
            return
        if self.lockstep and self.pending is not None and self.pending[0] == t:
            # the plant re-sent a sample we could not integrate to yet: the control for
            # t_prev was lost (e.g. this observer was restarted and matched the controller
            # late); re-sending the estimate at t_prev makes the controller answer it again
            self.health.event("control_rerequested", f"no control for t = {self.t_prev} yet")
            self._publish(self.t_prev)
        self.pending = (t, y)
        self.pending_rx = time.monotonic()
        if self.lockstep:
            self._process()
        else:
            self._tick()   # real time: on arrival, not a period later

    def _on_control(self, msg: Float64MultiArray) -> None:
        res = self.health.accept(msg, ["t", "u"], "control")
        if res is None:
            return
        t, (u,) = res
        if self.lockstep:
            if len(self.controls) >= MAX_BUFFERED_CONTROLS:
                self.controls.pop(next(iter(self.controls)))
            self.controls[t] = u
            self._process()
        else:
            self.u_latest = u
            self.recent.append((t, u))
            self.u_rx = time.monotonic()

    def _on_applied(self, msg: Float64MultiArray) -> None:
        """Real time: the plant holds u from its sample t on (an output waiting for it is
        integrated now).
        """
        res = self.health.accept(msg, ["t", "u"], "applied_control")
        if res is not None:
            t, (u,) = res
            self.applied.add(t, u)
            if self.pending is not None:
                self._tick()

    def _process(self) -> None:
        """Lockstep: integrate to the pending output once u(t_prev) is known."""
        if self.pending is None or self.t_prev not in self.controls:
            return
        u = self.controls[self.t_prev]
        self._step([(self.t_prev, self.pending[0], u)])
        for old in [tc for tc in self.controls if tc < self.t_prev]:
            del self.controls[old]

    def _tick(self) -> None:
        """Real time (an output, a report, the timer): integrate to the newest output with the
        controls the plant held, once they are reported (an output can be taken before the
        reports of the periods it ends: topics keep no order between them; a report later
        than a period is given up for the stamp rule).
        """
        if self.pending is None or self.u_latest is None:
            return
        pieces = self.applied.over(self.t_prev, self.pending[0])
        if pieces is None and self.applied.seen and \
                time.monotonic() - self.pending_rx < 1.0 / self.params.values["rate_hz"]:
            return
        timeout = self.params.values["input_timeout"]
        stale = timeout > 0.0 and time.monotonic() - self.u_rx > timeout
        if stale != self.stale:
            self.stale = stale
            self.health.set_state(
                DiagnosticStatus.WARN if stale else DiagnosticStatus.OK,
                f"control older than {timeout} s: integrating with the last one"
                if stale else "running")
        if stale:
            self.health.event("stale_control", f"no control for > {timeout} s")
        self._step(pieces if pieces is not None else self._held_by_stamp())

    def _held_by_stamp(self) -> list[tuple[float, float, float]]:
        """Real time without the plant's report: the newest control stamped at least a
        period before t_prev, over the whole interval.
        """
        t = self.pending[0]
        self.health.event("no_applied_control", f"no applied_control for [{self.t_prev}, {t}]"
                                                ": the control from the stamps")
        dt = 1.0 / self.params.values["rate_hz"]
        return [(self.t_prev, t, held_by_stamp(self.recent, self.t_prev, dt, self.u_latest))]

    def _step(self, pieces: list[tuple[float, float, float]]) -> None:
        """Integrate to the pending output over ``pieces`` [(start, end, u), ...] of held
        control (lockstep: one, the same ``step`` as pt_core's simulation).
        """
        t, y = self.pending
        try:
            xhat = observe_over(self.obs, pieces, self.t_prev, self.y_prev, t, y)
        except Exception as exc:  # never let an input take the node down
            self.obs.reset(self.xhat)   # a step of several pieces may have done some
            self.health.drop("output:step_error", repr(exc))
            self.pending = None
            return
        if not all(math.isfinite(v) for v in xhat):
            # gains too large for the sample period (guard.freeze_before too small): keep the
            # last finite estimate, never publish NaN/Inf, and say so
            self.obs.reset(self.xhat)
            self.health.set_state(DiagnosticStatus.ERROR, f"estimate not finite after t = {t}"
                                  " (raise guard.freeze_before): not published")
            self.health.event("estimate_not_finite", f"step to t = {t}")
            self.pending = None
            return
        self.t_prev, self.y_prev = t, y
        self.xhat = xhat.tolist()
        self.pending = None
        self._publish(t)

    def _publish(self, t: float) -> None:
        self.pub.publish(t, self.xhat)
        if self.status_pub.has_subscribers():
            phase = 0.0 if self.obs.phase(t) == "prescribed_time" else 1.0
            self.status_pub.publish(t, [phase, float(self.obs.gains(t)[0])])

    def diagnostics(self):
        t = self.t_prev
        return [("t", t), ("phase", self.obs.phase(t) if t is not None else None),
                ("xhat", self.xhat)]


def main(argv=None) -> int:
    """Run the observer node (``ros2 run pt_observer observer_node``)."""
    return run_node(ObserverNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())

"""``controller_node``: the control law of pt_core on a ROS 2 topic.

Subscribes ``state`` (or ``state_estimate`` when ``feedback: state_estimate``,
Theorem 2), publishes ``control`` ("t,u": the sample time of the input it was
computed from, and u), ``~/status`` ("t,phase,mu,u,u_raw,saturated,stale") and
``/diagnostics``; in real time also ``control_plan`` ("t,u1..um": the controls for
the m = ``latency.plan_steps`` samples after t, with ``latency.compensation: plan``,
which the default ``auto`` is on ``state``: :class:`pt_core.predict.ControlPlanner`;
``control`` then carries u1); ``~/reset`` (std_srvs/Trigger) starts a new episode.

Lockstep (``lockstep: true``): one control per input sample, published from
the subscription callback, so the closed loop is deterministic.  Real time:
the law is evaluated on the arrival of each input (``trigger: input``) or on
a ``rate_hz`` timer on the latest input (``trigger: timer``); with
``latency.compensation: model`` the input is first predicted forward to the
time its control will act (:class:`pt_core.predict.LatencyCompensator`, from the
control the plant reports on ``applied_control``; a sample that must not be
predicted is counted as ``events.no_prediction.<cause>`` on /diagnostics).
The control is stamped with the input's sample time; the law runs at that
time (or the predicted one), so tp counts from the episode start (t = 0 of
the plant).  Parameter changes (``ros2 param set /controller
ntv.k 8.0``) are validated by pt_core and take effect at the next sample.

Reference (:mod:`pt_core.reference`): the law runs on the error e = x - r,
in tau since the current segment began.  Sources, the latest segment start wins:
``reference.setpoint`` / ``reference.times`` / ``reference.values`` /
``reference.sine.*`` from the parameter file; ``ros2 param set /controller
reference.setpoint 1.5`` begins a segment at the next sample; the ``reference``
topic (Float64MultiArray, labels ``t,r`` or ``t,r,r_d1,...,r_dn``) begins one when a
stream starts (its first sample, or one more than ``reference.stream_gap`` after the
previous), and the law uses its sample with the latest t <= the input's time.  So a
stream wins over the file's setpoint from its first sample on, until a later setpoint
change, a later scheduled time, or a new stream; a malformed reference message is
dropped with its cause on ``/diagnostics`` and the loop keeps the last good one.
``~/reset`` (or an input time restarting at 0) starts the reference over.  A law that
does not track a reference (``law: linear``, ``song2017``) refuses ``reference.*``
with the rule, and drops every ``reference`` sample, counted as
``dropped.reference:law_<name>_cannot_track``: the loop goes on as without it.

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
from pt_core.reference import (Reference, Tracking, continue_controller,  # noqa: E402
                               stream_labels, untracked_cause)
from pt_core.predict import (ControlPlanner, LatencyCompensator, Prediction,  # noqa: E402
                             compensation_mode)
from pt_core.schedule import PHASE_NAMES  # noqa: E402
from pt_ros_common.lifecycle import ManagedNode  # noqa: E402
from pt_ros_common.messages import field_labels  # noqa: E402
from pt_ros_common.node_main import run_node  # noqa: E402
from pt_ros_common.qos import STATUS_QOS, data_qos, input_qos  # noqa: E402

STATUS_LABELS = ["t", "phase", "mu", "u", "u_raw", "saturated", "stale"]


class _LawFailed(Exception):
    """The law raised while a plan was computed (counted already)."""


class ControllerNode(ManagedNode):
    """Evaluates the configured pt_core law on each input sample."""

    def __init__(self) -> None:
        super().__init__("controller", "controller", build_controller)
        self.law = None
        self._clear()

    def _clear(self) -> None:
        self.last_t: Optional[float] = None
        self.last_input: Optional[tuple[float, list[float]]] = None
        self.last_out = None
        self.last_rx = 0.0
        self.stale = False
        self._clear_prediction()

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
        self._setup_prediction(v)   # applied_control before the input: taken first
        self.managed_input(self.topic, self._on_input,
                           input_qos(self.params.deployment["qos.reliability"], self.lockstep))
        self._setup_reference(qos)
        self.managed("service", self.create_service(Trigger, "~/reset", self._on_reset))
        self._clear()
        self.get_logger().info(
            f"law={v['law']} feedback={self.topic} n={v['order']} tp={v['tp']} "
            f"lockstep={self.lockstep}" + ("" if self.lockstep else
                                           f" trigger={v['trigger']} latency.compensation="
                                           f"{v['latency.compensation']} ("
                                           f"{self._compensation()})"))

    def start(self) -> None:
        if not self.lockstep:
            # trigger: timer evaluates the law on it; trigger: input only checks staleness
            self.active_timer(1.0 / self.params.values["rate_hz"], self._tick)

    def stop(self) -> None:
        """u = 0 once (stamped with the last input's time), then silence."""
        t = self.last_input[0] if self.last_input is not None else 0.0
        self._publish_override(t, 0.0)
        self.status_pub.publish(t, [-1.0, 0.0, 0.0, 0.0, 0.0, float(self.stale)])
        self.health.event("deactivated", f"published u = 0 for t = {t}; not answering")

    def on_params(self, values: dict, built) -> None:
        # used from the next sample on; a changed reference.setpoint begins a new segment there
        self.law = continue_controller(self.law, built, self._ref_params, values)
        self._ref_params = dict(values)
        if self.comp is not None:
            self.comp.delay.fixed = values["latency.periods"]
            self.comp.settle = values["latency.settle"]

    # -- inputs ----------------------------------------------------------------------------
    def _on_reset(self, request, response):
        self._clear()
        self._restart_reference()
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
            self._restart_reference()
            self._clear_prediction()
        self.last_input = (t, x)
        self.last_rx = time.monotonic()
        if self.lockstep:
            self._evaluate(t, x)
        else:
            self._realtime_input(t, x)

    def _tick(self) -> None:
        """Real time: the safe control when the input is stale, else (``trigger: timer``) the
        law on the latest input.
        """
        if self.last_input is None:
            return
        timeout = self.params.values["input_timeout"]
        if timeout > 0.0 and time.monotonic() - self.last_rx > timeout:
            self._publish_stale(self.last_input[0], timeout)
            return
        if self._awaiting is not None and time.monotonic() - self._awaiting_since >= self.comp.dt:
            self.health.event("applied_control_late", f"no applied_control for t = "
                              f"{self._awaiting} a period after its input: answered without")
            self._answer()
            return
        if self.on_input:
            return
        self._answer()

    def _answer(self) -> None:
        """Evaluate the law on the latest input (real time)."""
        self._awaiting = self._awaiting_since = None
        self._fresh()
        self._evaluate(*self.last_input)

    def _fresh(self) -> None:
        if self.stale:
            self.stale = False
            self.health.set_state(DiagnosticStatus.OK, "running")
            self.health.event("input_fresh", "input fresh again; law resumed")

    def _publish_stale(self, t: float, timeout: float) -> None:
        action = self.params.values["stale_action"]
        u = self.last_out.u if (action == "hold" and self.last_out is not None) else 0.0
        if not self.stale:
            self.stale = True
            self.health.set_state(DiagnosticStatus.WARN,
                                  f"input older than {timeout} s: publishing {action} u = {u}")
        self.health.event("stale_input", f"no {self.topic} for > {timeout} s; u = {u} ({action})")
        self._publish_override(t, u)
        self.status_pub.publish(t, [-1.0, 0.0, u, u, 0.0, 1.0])

    def _publish_override(self, t: float, u: float) -> None:
        """``u`` for the plant from now on, instead of the law (deactivated, stale input),
        stamped with the last input's time ``t``: as a control and, once plans went out, as a
        plan of u only (a plant holds a plan over a control of the same sample).
        """
        self.pub.publish(t, [u])
        if self.planner is not None and self.planner.planned:
            self.plan_pub.publish(t, [u] * self.planner.steps)

    def _evaluate(self, t: float, x: list[float]) -> None:
        if self._planning():
            self._evaluate_plan(t, x)
            return
        pred = self._predicted(t, x)
        out = self._law(pred.t, pred.x, t)
        if out is None:
            return
        if self.comp is not None:   # the time it is expected to act from, and u
            self.comp.sent(t, pred, out.u)
        self._publish(t, out)

    def _evaluate_plan(self, t: float, x: list[float]) -> None:
        """``latency.compensation: plan``: the first control of the plan on ``control`` as
        soon as it is known (the plant's next sample needs no more), then the controls of
        the next ``latency.plan_steps`` samples on ``control_plan``.
        """
        first = [True]

        def law(t_j: float, x_j: list) -> float:
            out = self._law(t_j, x_j, t)
            if out is None:
                raise _LawFailed
            if first:
                first.pop()
                self._publish(t, out)
            return out.u

        try:
            controls = self.planner.plan(t, x, law)
        except _LawFailed:   # counted; a plan cut short is not sent
            return
        self.plan_pub.publish(t, controls)

    def _law(self, t_law: float, x_law, t: float):
        """The law's output at ``(t_law, x_law)`` for the input of time ``t``: finite (u = 0
        when it overflowed, counted), or None after counting the error it raised.
        """
        try:
            out = self.law.compute(t_law, x_law)
        except Exception as exc:  # a law must never take the node down
            self.health.drop(f"{self.topic}:law_error", repr(exc))
            return None
        if not (math.isfinite(out.u) and math.isfinite(out.u_raw) and math.isfinite(out.mu)):
            # the law overflowed (a huge but finite input): publish 0 and never NaN/Inf
            self.health.event("non_finite_u", f"law returned u = {out.u}, u_raw = {out.u_raw} "
                                              f"at t = {t}; publishing 0")
            out = out._replace(u=0.0, u_raw=0.0, mu=out.mu if math.isfinite(out.mu) else 0.0)
        return out

    def _publish(self, t: float, out) -> None:
        """Publish the control computed for the input of time ``t``, and the status."""
        if out.saturated:
            self.health.event("saturated", f"|u_raw| = {abs(out.u_raw):.6g} > u_max")
        self.last_t = t
        self.last_out = out
        self.pub.publish(t, [out.u])
        self.status_pub.publish(
            t, [float(out.phase), out.mu, out.u, out.u_raw, float(out.saturated), 0.0])

    # -- reference ------------------------------------------------------------------------------
    def _setup_reference(self, qos) -> None:
        """The ``reference`` topic and the parameters the next change is compared with."""
        n = self.params.values["order"]
        self._untracked = untracked_cause(self.params.values["law"])
        self._ref_params = dict(self.params.values)
        self._ref_labels = {",".join(stream_labels(n, d)): stream_labels(n, d)
                            for d in (False, True)}
        self._ref_last_t: Optional[float] = None
        self.managed_input("reference", self._on_reference, qos)

    def _restart_reference(self) -> None:
        """A new episode: the reference from the parameters, no stream, no run-time segment."""
        self.law = build_controller(self.params.values)
        self._ref_params = dict(self.params.values)
        self._ref_last_t = None

    def _on_reference(self, msg: Float64MultiArray) -> None:
        """A sample of a streamed trajectory; a malformed one, or any one for a law that does
        not track, is dropped with its cause.
        """
        if self._untracked is not None:
            self.health.drop(f"reference:{self._untracked}",
                             f"law {self.params.values['law']!r} does not track a reference")
            return
        dims = msg.layout.dim
        label = dims[0].label if len(dims) == 1 else ""
        labels = self._ref_labels.get(label, self._ref_labels[max(self._ref_labels, key=len)])
        res = self.health.accept(msg, labels, "reference", self._ref_last_t)
        if res is None:
            return
        t, vals = res
        if self._ref_last_t is not None and t == 0.0 and self._ref_last_t > 0.0:
            self._ref_last_t = None  # a stream restarted at t = 0: a new episode upstream
        if not isinstance(self.law, Tracking):
            self.law = Tracking(self.law, Reference(self.law.n, self.params.values))
        try:
            self.law.reference.add_stream_sample(t, vals)
        except ValueError as exc:  # a repeated sample time
            self.health.drop("reference:time_not_increasing", str(exc))
            return
        self._ref_last_t = t

    def _reference_diagnostics(self) -> list:
        law = self.law
        if not isinstance(law, Tracking) or law.last_segment is None:
            return [("reference", "none (regulation to 0)")]
        seg = law.last_segment
        return [("reference", seg.source if seg.source != "setpoint" else f"setpoint {seg.value}"),
                ("segment_start", seg.start), ("r", law.last_r[0])]

    def diagnostics(self):
        out = self.last_out
        return [("t", self.last_t), ("phase", PHASE_NAMES.get(out.phase) if out else None),
                ("input_stale", self.stale),
                ("mu", out.mu if out else None), ("u", out.u if out else None),
                ("law", self.params.values["law"])] + self._reference_diagnostics() + \
            self._prediction_values()

    # -- real time: input trigger and latency compensation (pt_core.predict) -----------
    def _setup_prediction(self, v: dict) -> None:
        """The latency compensation of real time and the plant's ``applied_control`` (none
        in lockstep).
        """
        self.on_input = v["trigger"] == "input"
        self.comp = self.planner = None
        if not self.lockstep:
            self.comp = LatencyCompensator(v["system.a"], 1.0 / v["rate_hz"],
                                           v["latency.periods"], v["latency.settle"])
            # one record of the plant's reports, the compensator's
            self.planner = ControlPlanner(v["system.a"], v["rate_hz"], v["latency.plan_steps"],
                                          self.comp.applied)
            self.plan_pub = self.managed_publisher(
                "control_plan", field_labels("u", v["latency.plan_steps"]),
                data_qos(self.params.deployment["qos.reliability"]))
            # the newest report only, like an input: a reliable reader that keeps them all
            # waits for a lost one to be resent (seconds, after a stall) before the next
            self.managed_input("applied_control", self._on_applied,
                               input_qos(self.params.deployment["qos.reliability"], False))

    def _clear_prediction(self) -> None:
        self.arrival_cause: Optional[str] = None
        self._awaiting: Optional[float] = None   # an input waiting for the plant's report
        self._awaiting_since: Optional[float] = None   # since when inputs wait
        if getattr(self, "comp", None) is not None:
            self.comp.reset()
            self.planner.reset()

    def _on_applied(self, msg: Float64MultiArray) -> None:
        """The plant holds u from its sample t on: where the prediction of t starts."""
        res = self.health.accept(msg, ["t", "u"], "applied_control")
        if res is not None:
            t, (u,) = res
            self.comp.report(t, u)   # the planner reads the same reports
            if self._awaiting is not None and self.comp.applied.at(self._awaiting) is not None:
                self._answer()

    def _realtime_input(self, t: float, x: list[float]) -> None:
        """Real time: note the input's arrival (for the delay); ``trigger: input``: answer it,
        once the plant's report of its sample is there when compensating (two topics keep no
        order between them: the report, published first, may be taken after the input; the
        timer answers without it a period later).
        """
        self.arrival_cause = self.comp.arrived(t, self.last_rx)
        if not self.on_input:
            return
        if self._compensation() != "none" and self.comp.applied.seen \
                and self.comp.applied.at(t) is None:
            self._awaiting = t
            if self._awaiting_since is None:   # a newer input waits no longer than the first
                self._awaiting_since = self.last_rx
            return
        self._answer()

    def _compensation(self) -> str:
        """What ``latency.compensation`` does here (``auto`` resolved by ``feedback``)."""
        return compensation_mode(self.params.values["latency.compensation"], self.topic)

    def _planning(self) -> bool:
        """Whether this answer is a plan (real time, compensation ``plan``)."""
        return not self.lockstep and self._compensation() == "plan"

    def _predicted(self, t: float, x: list[float]) -> Prediction:
        """Where to evaluate the law: the input itself in lockstep or without compensation;
        with ``latency.compensation: model`` the input predicted to the time its control
        will act, or as it is when this sample must not be predicted (the cause counted as
        ``no_prediction.<cause>``).
        """
        if self.lockstep or self._compensation() == "none":
            return Prediction(t, x, 0, None)
        pred = self.comp.predict(t, x, time.monotonic(), self.arrival_cause)
        if pred.cause is not None:
            self.health.event(f"no_prediction.{pred.cause}",
                              f"input t = {t}: law on the input as is")
        return pred

    def _prediction_values(self):
        if self.lockstep:
            return []
        c, p = self.comp, self.planner
        return [("prediction.samples", c.predicted), ("prediction.periods", c.horizon),
                ("prediction.from_applied_control", c.reported), ("plan.sent", p.planned),
                ("plan.from_applied_control", p.reported)]


def main(argv=None) -> int:
    """Run the controller node (``ros2 run pt_controller controller_node``)."""
    return run_node(ControllerNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())

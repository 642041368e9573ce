"""``plant_node``: a canonical-form plant (eq. 1) simulated between samples.

Publishes ``state`` ("t,x1..xn"), ``output`` ("t,y"), ``/clock`` (the sample
time, for ``use_sim_time``), ``~/status`` ("t,k,done,u,stale") and
``/diagnostics``; subscribes ``control`` ("t,u"); ``~/reset``
(std_srvs/Trigger) restarts the episode at t = 0 from ``x0``.

Sample k is taken at t_k = k / rate_hz; between samples the plant is
integrated with the held control by :meth:`pt_core.plant.CanonicalPlant.step`,
the very call of pt_core's sampled-data simulation.

Lifecycle (:mod:`pt_ros_common.lifecycle`): ``configure`` builds the plant and
its topics; the first ``activate`` after it begins an episode at t = 0 (a later
one resumes it); ``deactivate`` stops advancing.  An episode's first sample goes
out once a controller publishes ``control`` and every subscriber of the plant's
topics that the graph shows is matched, so a recorder started first records
the episode from t = 0 (``autostart: false``: only after a ``~/reset`` call).

Lockstep (``lockstep: true``): sample k is published, and the plant advances
only when the control stamped t_k arrives; if none comes within
``lockstep_timeout`` (wall clock) the sample is published again.  The loop is
then deterministic under any CPU load and runs as fast as the nodes answer
(not at ``rate_hz``).  Real time: a thread of its own
(:class:`pt_ros_common.realtime.DeadlineClock`, at the node's ``sched_priority``) wakes at
the absolute deadlines of ``rate_hz``, publishes sample k and integrates to k + 1 with
the latest control received; the executor's thread only takes the controls and hands the
newest over (:class:`pt_ros_common.realtime.Latest`), and a lock keeps an episode's state
whole between the two threads (reset, parameters, diagnostics).  Simulated time keeps wall
time (:class:`pt_ros_common.realtime.WallClockSync`): a tick that comes late (a loaded
machine) first integrates the periods it missed with the control held, so sample k is the
state at k / rate_hz seconds of wall time after the episode's start; those samples are not
published, and ``/diagnostics`` counts them (``timer.caught_up_periods``; a gap of more
than :data:`MAX_CATCH_UP_S` is not integrated but re-phased, ``events.clock_jump``).
With each published sample the plant says which control it holds from then on:
``applied_control`` ("t,u": u is applied over [t, t + 1/rate_hz)), what the observer
integrates with and the controller's prediction starts from (only while someone
subscribes).  When the episode ends (``duration``)
the plant publishes its last sample once, says so on ``~/status`` (done = 1)
and ``/diagnostics``, and stays silent until a reset.

``interface: joint`` makes the plant a ros2_control robot of one joint instead
(``joint_states`` out, ``<controller_name>/commands`` in; no ``state``, ``output``,
``control``, ``/clock``): :mod:`pt_plant_sim.joint_mode`, called at the ``joint_io`` hooks.

``/diagnostics`` also reports the loop latency (``latency.*``: from publishing
sample k to the arrival of the first control stamped t_k) and, in real time,
the timer's period jitter and missed periods (``timer.*``).
"""

from __future__ import annotations

from pt_ros_common import signals  # noqa: F401  first: SIGINT while importing is no traceback

import math  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from typing import Optional  # noqa: E402

import numpy as np  # noqa: E402
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from rclpy.time import Time  # noqa: E402
from rosgraph_msgs.msg import Clock as ClockMsg  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from pt_core.config import build_plant  # noqa: E402
from pt_core.joint import check_plant_interface  # noqa: E402
from pt_core.simulate import sample_index, sample_time  # noqa: E402
from pt_plant_sim.joint_mode import JointInterface  # noqa: E402
from pt_ros_common.health import DurationHistogram, TimerStats  # noqa: E402
from pt_ros_common.lifecycle import ManagedNode  # noqa: E402
from pt_ros_common.messages import field_labels  # noqa: E402
from pt_ros_common.node_main import run_node  # noqa: E402
from pt_ros_common.qos import DATA_QOS, STATUS_QOS, data_qos, input_qos  # noqa: E402
from pt_ros_common.realtime import Latest, WallClockSync  # noqa: E402

STATUS_LABELS = ["t", "k", "done", "u", "stale"]
SENT_RING = 256   # publish times of the last samples, for the loop latency
#: How long an episode waits for the graph's subscribers to be matched before it starts anyway
#: (a subscriber with an incompatible QoS or type is never matched).
MATCH_WAIT_S = 5.0
#: Real time: a tick later than this is a clock jump (suspend, debugger), not load: the plant
#: re-phases its wall clock instead of integrating the whole gap.
MAX_CATCH_UP_S = 1.0


class PlantNode(ManagedNode):
    """Simulates the plant and publishes its samples."""

    def __init__(self) -> None:
        super().__init__("plant", "plant", build_plant)
        self.timing: Optional[TimerStats] = None
        self.latency = DurationHistogram()
        self.work = DurationHistogram()   # real time: from a tick's wake-up to its end
        self.joint_io = None   # interface: joint (pt_plant_sim.joint_mode.JointInterface)
        # real time: the episode's state is shared by the clock's thread (ticks) and the
        # executor's (reset, parameters, diagnostics); the newest control comes through
        # ``held`` as one (u, monotonic time received) pair
        self._lock = threading.Lock()
        self.held = Latest((0.0, time.monotonic()))

    # -- lifecycle ---------------------------------------------------------------------------
    def setup(self, built) -> None:
        v = self.params.values
        self.plant, self.x0 = built
        self.rate = v["rate_hz"]
        self.dt = 1.0 / self.rate
        self.lockstep = v["lockstep"]
        self.n = v["order"]
        qos = data_qos(self.params.deployment["qos.reliability"])
        self.pub_status = self.managed_publisher("~/status", STATUS_LABELS, STATUS_QOS,
                                                 watch=False)
        self.pub_applied = None
        if not self._setup_joint_interface(v):   # else joint_states and commands (below)
            self.pub_state = self.managed_publisher("state", field_labels("x", self.n), qos)
            self.pub_output = self.managed_publisher("output", ["t", "y"], qos)
            if not self.lockstep:
                self.pub_applied = self.managed_publisher("applied_control", ["t", "u"], qos)
            self.pub_clock = (self.managed("lifecycle_publisher",
                                           self.create_lifecycle_publisher(
                                               ClockMsg, "/clock", DATA_QOS))
                              if v["publish_clock"] else None)
            self.managed_input("control", self._on_control,
                               input_qos(self.params.deployment["qos.reliability"],
                                         self.lockstep))
        self.managed("service", self.create_service(Trigger, "~/reset", self._on_reset))
        self.armed = v["autostart"]
        self.timing = TimerStats(self.dt)
        self.sync = WallClockSync(self.dt, MAX_CATCH_UP_S)
        self._start_episode()
        self.get_logger().info(f"n={self.n} rate={self.rate} Hz lockstep={self.lockstep} "
                               f"x0={self.x0.tolist()} duration={v['duration']}")

    def start(self) -> None:
        if self.started and not self.done:
            self.last_publish = -1e9   # resume: re-send the sample we stopped at
        self.sync.rephase()   # real time: wall time counts again from this activation
        if self.lockstep:
            period = min(0.02, self.params.values["lockstep_timeout"])
            self.active_timer(period, self._watchdog)
        else:
            self.active_clock(self.dt, self._tick)

    def on_params(self, values: dict, built) -> None:
        # x0, disturbance and noise apply from the next episode; substeps at once
        with self._lock:
            self.plant, self.x0 = built

    # -- episode ---------------------------------------------------------------------------
    def _start_episode(self) -> None:
        self.k = 0
        self.x = np.array(self.x0, dtype=float)
        self.u = 0.0
        self.held.put((0.0, time.monotonic()))
        self._timeout_from = time.monotonic()   # control timeouts count from the start
        self.stale = False
        self.timing.reset()
        self.work.reset()
        self.latency.reset()
        self.sync.reset()
        self._sent: list = [(None, 0.0)] * SENT_RING   # (k, monotonic time of publishing k)
        self._answered = -1                             # last k whose first control came
        self.health.set_state(DiagnosticStatus.OK, "running")   # a new episode clears errors
        self.started = False
        self._match_wait_since: Optional[float] = None
        self.done = False
        self.final_sent = False
        self.last_publish = -1e9
        self.output_first = False
        duration = self.params.values["duration"]
        self.last_k: Optional[int] = sample_index(duration, self.rate) if duration > 0 else None

    def _on_reset(self, request, response):
        with self._lock:
            self.armed = True
            self._start_episode()
        self.health.event("reset", "episode restarted at t = 0 (service)")
        if self.lockstep and self.active:
            self._watchdog()
        response.success = True
        response.message = f"plant reset to x0 = {self.x0.tolist()}"
        return response

    def _finish(self, why: str) -> None:
        self.done = True
        self.health.set_state(DiagnosticStatus.OK, f"episode finished at t = {self.t} ({why}); "
                                                   "holding until ~/reset")

    # -- samples ---------------------------------------------------------------------
    @property
    def t(self) -> float:
        return sample_time(self.k, self.rate)

    def _publish_sample(self, applied: Optional[float] = None,
                        stale: Optional[bool] = None) -> None:
        """Publish sample k; ``applied`` (real time): the control held from it on.  The status
        says the control of the period that ended at k, and whether it was stale (``stale``,
        default the current state).
        """
        if self.joint_io is not None:   # ros2_control joint mode
            self._sent[self.k % SENT_RING] = (self.k, time.monotonic())
            self.joint_io.publish_sample(applied)
            self.last_publish = time.monotonic()
            return
        t = self.t
        # the topic the loop waits for goes first (state, or output when only an observer
        # listens, see _ready), after applied_control only, which its reader takes before
        # the sample it is of: the others are then off the loop's critical path
        y = self.plant.output(self.x, self.k, t)
        x = self.x.tolist()
        self._sent[self.k % SENT_RING] = (self.k, time.monotonic())
        if applied is not None and self.pub_applied.has_subscribers():
            self.pub_applied.publish(t, [applied])
        if self.output_first:
            self.pub_output.publish(t, [y])
            self.pub_state.publish(t, x)
        else:
            self.pub_state.publish(t, x)
            self.pub_output.publish(t, [y])
        if self.pub_clock is not None and self.pub_clock.get_subscription_count():
            self.pub_clock.publish(ClockMsg(clock=Time(nanoseconds=round(t * 1e9)).to_msg()))
        stale = self.stale if stale is None else stale
        self.pub_status.publish(t, [float(self.k), float(self.done), self.u, float(stale)])
        self.last_publish = time.monotonic()

    def _advance(self, u: float) -> None:
        self.u = u
        x = self.plant.step(self.x, u, self.t, self.dt)
        if not all(map(math.isfinite, x.tolist())):
            # keep the last finite sample (never publish NaN/Inf) and stop the episode
            self.health.event("state_not_finite", f"integration from t = {self.t} with u = {u}")
            self._finish(f"state not finite after it with u = {u}")
            self.health.set_state(DiagnosticStatus.ERROR, f"state not finite after t = "
                                  f"{self.t} (u = {u}): episode stopped")
            return
        self.x = x
        self.k += 1
        if self.last_k is not None and self.k >= self.last_k:
            self._finish("duration reached")

    def _all_matched(self) -> bool:
        """Every subscriber of the plant's topics that the graph shows is matched."""
        pubs = [(self.pub_state.publisher, "state"), (self.pub_output.publisher, "output"),
                (self.pub_status.publisher, "~/status")]
        if self.pub_clock is not None:
            pubs.append((self.pub_clock, "/clock"))
        if self.pub_applied is not None:
            pubs.append((self.pub_applied.publisher, "applied_control"))
        return all(p.get_subscription_count() >= self.count_subscribers(
            self.resolve_topic_name(name)) for p, name in pubs)

    def _awaited_node_subscribed(self) -> bool:
        """``wait_for_node``: that node is on the graph as a subscriber of ``state`` or
        ``output`` (its endpoints are then counted by :meth:`_all_matched`, which waits for
        every counted one to be matched).
        """
        wanted = self.params.values["wait_for_node"]
        if not wanted:
            return True
        for topic in ("state", "output"):
            for info in self.get_subscriptions_info_by_topic(self.resolve_topic_name(topic)):
                ns = info.node_namespace.rstrip("/")
                if f"{ns}/{info.node_name}" == wanted:
                    return True
        return False

    def _ready(self) -> bool:
        """Whether the episode may start: armed, a controller and a consumer on the graph,
        and every subscriber matched (or :data:`MATCH_WAIT_S` waited for that).
        """
        if not self.armed:
            return False
        if self.joint_io is not None:   # ros2_control joint mode
            return self.joint_io.ready()
        n_state = self.count_subscribers(self.resolve_topic_name("state"))
        self.output_first = n_state == 0   # output feedback only: an observer waits for y
        consumers = n_state + self.count_subscribers(self.resolve_topic_name("output"))
        if not (self.count_publishers(self.resolve_topic_name("control")) > 0 and consumers):
            self._match_wait_since = None
            return False
        if not self._awaited_node_subscribed():
            return False
        if self._all_matched():
            return True
        now = time.monotonic()
        if self._match_wait_since is None:
            self._match_wait_since = now
        if now - self._match_wait_since < MATCH_WAIT_S:
            return False
        self.health.event("unmatched_subscribers", f"a subscriber of the plant's topics was "
                          f"not matched within {MATCH_WAIT_S} s (QoS or type?); starting")
        return True

    def _watchdog(self) -> None:
        """Lockstep: start when a consumer is there, re-publish a sample nobody answered."""
        if not self.started:
            if not self._ready():
                return
            self.started = True
            self._publish_sample()
            return
        if self.done:
            return   # the last sample went out once; nothing is re-sent after the end
        timeout = self.params.values["lockstep_timeout"]
        if time.monotonic() - self.last_publish >= timeout:
            self.health.event("republish", f"no control for t = {self.t}; sample re-sent")
            self._publish_sample()

    def _tick(self, _k: int, now: float) -> None:
        """Real time, on the clock's thread: publish sample k, then integrate to k + 1 with the
        control held (the deadline index is not needed: wall time says which sample is due).
        """
        with self._lock:
            if self.done:
                if not self.final_sent:   # the last sample, once, with done = 1
                    self.final_sent = True
                    self.timing.tick(now)
                    self._publish_sample()
                return
            if not self.started:
                if not self._ready():
                    return
                self.started = True
                self._timeout_from = now   # control timeouts count from the start
            self.timing.tick(now)
            if not self._keep_wall_time(now):
                return
            was_stale = self.stale   # of the period that ends here, as the status says
            u = self._held_control(now)
            self._publish_sample(u, was_stale)
            self._advance(u)
            self.work.add(time.monotonic() - now)

    # -- real time: simulated time keeps wall time --------------------------------------------
    def _keep_wall_time(self, now: float) -> bool:
        """Integrate, with the control held, the whole periods a late tick missed
        (:class:`WallClockSync`); False when this tick is not to publish: the episode ended
        while catching up, or the tick came early (the sample is out already).
        """
        jumps = self.sync.clock_jumps
        behind = self.sync.catch_up(self.k, now)
        if behind == WallClockSync.EARLY:
            return False
        if self.sync.clock_jumps != jumps:
            self.health.event("clock_jump", f"tick more than {MAX_CATCH_UP_S} s late at t = "
                                            f"{self.t}: wall clock re-phased, not integrated")
            return True
        # the control the plant held meanwhile, without counting these periods as samples
        # (events.stale_control counts published samples)
        u = self.u if self.stale else self.held.get()[0]
        for _ in range(behind):
            self._advance(u)
            self.sync.integrated()
            if self.done:
                return False
        return True

    def _held_control(self, now: float) -> float:
        """Real time: the latest control, or stale_control once it is too old."""
        if self.joint_io is not None:   # ros2_control joint mode: the held command
            return self.joint_io.held_control()
        v = self.params.values
        timeout = v["control_timeout"]
        u, received = self.held.get()
        if timeout > 0.0 and now - max(received, self._timeout_from) > timeout:
            if not self.stale:
                self.stale = True
                self.health.set_state(DiagnosticStatus.WARN, f"control older than {timeout} s:"
                                                             f" applying {v['stale_control']}")
            self.health.event("stale_control", f"no control for > {timeout} s "
                                               f"({v['stale_control']})")
            return u if v["stale_control"] == "hold" else 0.0
        if self.stale:
            self.stale = False
            self.health.set_state(DiagnosticStatus.OK, "running")
            self.health.event("control_fresh", "control fresh again")
        return u

    def _on_control(self, msg: Float64MultiArray) -> None:
        res = self.health.accept(msg, ["t", "u"], "control")
        if res is None:
            return
        t, (u,) = res
        self._note_latency(t)
        if not self.lockstep:
            self.held.put((u, time.monotonic()))   # the clock's thread takes it at its tick
            return
        if self.done or not self.started:
            return  # the answer to the last sample, or a control before the episode
        if t != self.t:
            # never integrated: a late answer to a sample the plant has left (the controller
            # answers every re-sent sample), or a time the plant has not published
            self.health.event("control_for_past_sample" if t < self.t else
                              "control_for_unpublished_sample",
                              f"control for t = {t} at sample t = {self.t}: not applied")
            return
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

    def diagnostics(self):
        with self._lock:   # one consistent sample (the percentiles below need no lock)
            now = [("t", self.t), ("k", self.k), ("done", self.done), ("u", self.u),
                   ("norm_x", float(np.linalg.norm(self.x)))]
            wall = [] if self.lockstep else self.sync.values()
        work = [] if self.lockstep or not self.work.count else [
            (f"timer.work_{k}", f"{v:.6g}") for k, v in self.work.summary_ms().items()]
        return now + self.timing.values() + work + self._latency_values() + wall + \
            (self.joint_io.diagnostics() if self.joint_io else [])

    def _latency_values(self):
        if not self.latency.count:
            return []
        return [("latency.samples", self.latency.count)] + [
            (f"latency.{k}", f"{v:.6g}") for k, v in self.latency.summary_ms().items()]


    # -- ros2_control joint mode (interface: joint; pt_plant_sim.joint_mode) ------------------
    def _setup_joint_interface(self, v: dict) -> bool:
        """Create the joint interface when ``interface: joint``; whether it did."""
        self.joint_io = None
        jmap = check_plant_interface(v)
        if jmap is None:
            return False
        self.pub_clock = None   # the joint mode's time is the ROS clock, as a robot's
        self.joint_io = JointInterface(self, jmap)
        return True


def main(argv=None) -> int:
    """Run the plant node (``ros2 run pt_plant_sim plant_node``)."""
    return run_node(PlantNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())

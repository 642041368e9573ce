"""``plant_node``: a canonical-form plant (eq. 1) simulated between samples.

Publishes ``state`` ("t,x1..xn"), ``output`` ("t,y"), ``/clock`` (the sample
time, for ``use_sim_time``), ``~/status`` ("t,k,done,u,stale") and
``/diagnostics``; subscribes ``control`` ("t,u") and, in real time, ``control_plan``
("t,u1..um": the controls for the m samples after t); ``~/reset``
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
the newest control received, or the entry for sample k of the newest plan
(:class:`pt_core.predict.HeldControl`: each newest by the sample it was computed from; after
a plan's last entry that entry is held); the executor's thread only takes the controls and
hands the newest over (:class:`pt_ros_common.realtime.Latest`), and a lock keeps an
episode's state whole between the two threads (reset, parameters, diagnostics).  Simulated
time keeps wall time (:class:`pt_ros_common.realtime.WallClockSync`): a tick that comes late
(a loaded machine) first integrates the periods it missed with the control held (a plan's
entry for each), so sample k is the state at k / rate_hz seconds of wall time after the
episode's start; those samples are not published, and ``/diagnostics`` counts them
(``timer.caught_up_periods``; a gap of more than :data:`MAX_CATCH_UP_S` is not integrated
but re-phased, ``events.clock_jump``).
With each published sample the plant says which control it holds from then on:
``applied_control`` ("t,u": u is applied over [t, t + 1/rate_hz)), what the observer
integrates with and the controller's prediction starts from (only while someone
subscribes).  When the episode ends (``duration``)
the plant publishes its last sample once, says so on ``~/status`` (done = 1)
and ``/diagnostics``, and stays silent until a reset.

The topics are an interface object's (:mod:`pt_plant_sim.canonical_mode`, the protocol
``PlantInterface``): ``interface: state`` (the default) has the ones above;
``interface: joint`` makes the plant a ros2_control robot of one joint instead
(``joint_states`` out, ``<controller_name>/commands`` in; no ``state``, ``output``,
``control``, ``/clock``): :mod:`pt_plant_sim.joint_mode`.  When an episode may start is
:class:`pt_plant_sim.start_gate.StartGate`'s.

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
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from pt_core.config import build_plant  # noqa: E402
from pt_core.joint import check_plant_interface  # noqa: E402
from pt_core.predict import MAX_PLAN_STEPS, HeldControl  # noqa: E402
from pt_core.simulate import sample_index, sample_time  # noqa: E402
from pt_plant_sim.canonical_mode import CanonicalInterface  # noqa: E402
from pt_plant_sim.joint_mode import JointInterface  # noqa: E402
from pt_ros_common.health import DurationHistogram, TimerStats  # noqa: E402
from pt_ros_common.lifecycle import ManagedNode  # noqa: E402
from pt_ros_common.messages import field_labels  # noqa: E402
from pt_ros_common.node_main import run_node  # noqa: E402
from pt_ros_common.qos import STATUS_QOS  # noqa: E402
from pt_ros_common.realtime import Latest, WallClockSync  # noqa: E402

STATUS_LABELS = ["t", "k", "done", "u", "stale"]
SENT_RING = 256   # publish times of the last samples, for the loop latency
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
        self.io = None   # the topics: CanonicalInterface or JointInterface (setup)
        # real time: the episode's state is shared by the clock's thread (ticks) and the
        # executor's (reset, parameters, diagnostics); the newest control or plan comes
        # through ``held`` as one HeldControl
        self._lock = threading.Lock()
        self.held = Latest(self._nothing_held())

    # -- lifecycle ---------------------------------------------------------------------------
    def setup(self, built) -> None:
        v = self.params.values
        self.plant, self.x0 = built
        self.rate = v["rate_hz"]
        self.dt = 1.0 / self.rate
        self.lockstep = v["lockstep"]
        self.n = v["order"]
        self.pub_status = self.managed_publisher("~/status", STATUS_LABELS, STATUS_QOS,
                                                 watch=False)
        jmap = check_plant_interface(v)
        # interface: joint's time is the ROS clock, as a robot's: no /clock
        self.io = CanonicalInterface(self) if jmap is None else JointInterface(self, jmap)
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
        self.held.put(self._nothing_held())
        self._timeout_from = time.monotonic()   # control timeouts count from the start
        self.stale = False
        self.timing.reset()
        self.work.reset()
        self.latency.reset()
        self.sync.reset()
        self.io.reset()
        self._sent: list = [(None, 0.0)] * SENT_RING   # (k, monotonic time of publishing k)
        self._answered = -1                             # last k whose first control came
        self.health.set_state(DiagnosticStatus.OK, "running")   # a new episode clears errors
        self.started = False
        self.done = False
        self.final_sent = False
        self.last_publish = -1e9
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
        """Publish sample k through the interface; ``applied`` (real time): the control held
        from it on.  Then the status: the control of the period that ended at k, and whether
        it was stale (``stale``, default the current state).
        """
        self._sent[self.k % SENT_RING] = (self.k, time.monotonic())
        self.io.publish_sample(applied)
        stale = self.stale if stale is None else stale
        self.pub_status.publish(self.t, [float(self.k), float(self.done), self.u, float(stale)])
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

    def _ready(self) -> bool:
        """Whether the episode may start: armed, and the interface's peers there."""
        return self.armed and self.io.ready()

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
            u = self.io.held_control(now)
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
        # the control the plant held meanwhile (a plan's entry for each period), without
        # counting these periods as samples (events.stale_control counts published samples)
        for _ in range(behind):
            self._advance(self.io.caught_up_control(self.t))
            self.sync.integrated()
            if self.done:
                return False
        return True

    @staticmethod
    def _nothing_held() -> HeldControl:
        """u = 0 until the episode's first control (any control is newer)."""
        return HeldControl(received=time.monotonic())

    def _hold(self, source: float, update) -> None:
        """Real time: hand the clock's thread ``update(held)`` (a control or a plan computed
        from sample ``source`` added), unless it is None (older than the one held); one
        computed from a sample the plant has not published (an old episode's, after a reset)
        is counted and never applied.
        """
        if source > self.t:
            self.health.event("control_for_unpublished_sample", f"control from t = "
                              f"{source} at sample t = {self.t}: not applied")
            return
        new = update(self.held.get())
        if new is not None:
            self.held.put(new)   # the clock's thread takes it at its tick

    def _on_control(self, msg: Float64MultiArray) -> None:
        res = self.health.accept(msg, ["t", "u"], "control")
        if res is None:
            return
        t, (u,) = res
        self._note_latency(t)
        if not self.lockstep:
            self._hold(t, lambda held: held.with_control(t, u, time.monotonic()))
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

    def _on_plan(self, msg: Float64MultiArray) -> None:
        """Real time: a plan ("t,u1..um"), the controls for the m samples after t."""
        m = min(max(len(msg.data) - 1, 1), MAX_PLAN_STEPS)
        res = self.health.accept(msg, field_labels("u", m), "control_plan")
        if res is not None:
            t, controls = res
            self._hold(t, lambda held: held.with_plan(t, controls, time.monotonic()))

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
            self.io.diagnostics()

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

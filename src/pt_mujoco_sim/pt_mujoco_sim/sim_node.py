"""``mujoco_sim_node``: a MuJoCo robot that behaves as a ros2_control robot.

What a robot with a ``joint_state_broadcaster`` and a forward command controller offers:

* ``joint_states`` (``sensor_msgs/JointState``) at every sample: every hinge and slide joint
  of the model, position, velocity and the actuator's effort, stamped with the ROS clock at
  the episode start plus the sample time;
* ``<controller_name>/commands`` (``std_msgs/Float64MultiArray``), applied as
  ``forward_command_controller`` applies it: one finite value per joint of ``joints``
  (otherwise dropped and counted, ``dropped.commands:length`` / ``commands:non_finite``),
  the layout ignored, each value clamped to its actuator's ``ctrlrange`` as hardware would
  (counted, ``clamped.<joint>``), held until the next command (0 before the first): an
  effort for a motor, a velocity for a velocity servo.

The model (``model``: a shipped name or an MJCF / URDF path) starts at ``q0`` / ``qd0``;
one control period is ``substeps`` MuJoCo steps (:class:`pt_mujoco_sim.robot.Robot`).

Two clocks.  **Lockstep** (``lockstep: true``): sample k is published, and the robot
advances one period only when the command answering it arrives (the first valid command
after it; the bridge answers each sample once); ``/clock`` carries the sample's stamp; a
sample nobody answered within ``lockstep_timeout`` is published again.  Deterministic: equal
to :func:`pt_mujoco_sim.episode.run_lockstep`.  **Real time**: a wall-clock ``rate_hz``
timer calls :meth:`MujocoSimNode.advance` (publish sample k, then one period with the latest
command held at every physics step); a tick that comes late does not make up the periods
it missed (simulated time then runs behind wall time: ``real_time_factor`` on
``/diagnostics``).  ``~/status`` ("t,k,done" and each command held), ``/diagnostics``,
``~/reset`` (a new episode from ``q0``, ``qd0``).  When the episode ends (``duration``) the
last sample is published once and the robot holds until a reset.
"""

from __future__ import annotations

from pt_ros_common import signals  # noqa: F401  first: SIGINT while importing is no traceback

import time  # noqa: E402
from typing import Optional  # noqa: E402

import mujoco  # noqa: E402
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from rclpy.time import Time  # noqa: E402
from rosgraph_msgs.msg import Clock as ClockMsg  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from pt_core.robot import SIM  # noqa: E402
from pt_mujoco_sim.episode import stamp_offset_ns  # noqa: E402
from pt_mujoco_sim.robot import Robot  # noqa: E402
from pt_ros_common.health import TimerStats  # noqa: E402
from pt_ros_common.lifecycle import ManagedNode  # noqa: E402
from pt_ros_common.node_main import run_node  # noqa: E402
from pt_ros_common.qos import COMMAND_QOS, DATA_QOS, STATUS_QOS  # noqa: E402


def build_robot(p) -> Robot:
    """The simulator's :class:`Robot` from its parameters (checks ``q0`` / ``qd0`` too)."""
    robot = Robot(p["model"], p["joints"], p["rate_hz"], p["substeps"])
    robot.reset(p["q0"], p["qd0"])
    return robot


class MujocoSimNode(ManagedNode):
    """The robot (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__(SIM, SIM, build_robot)
        self.robot: Optional[Robot] = None

    # -- lifecycle ---------------------------------------------------------------------------
    def setup(self, built: Robot) -> None:
        v = self.params.values
        self.robot = built
        self.rate = v["rate_hz"]
        self.lockstep = v["lockstep"]
        self.pub_js = self.managed_lifecycle_publisher(JointState, "joint_states", COMMAND_QOS)
        self.pub_status = self.managed_publisher(
            "~/status", ["t", "k", "done"] + [f"command.{j}" for j in built.joints],
            STATUS_QOS, watch=False)
        self.pub_clock = None
        if self.lockstep and v["publish_clock"]:
            self.pub_clock = self.managed_lifecycle_publisher(ClockMsg, "/clock", DATA_QOS)
        topic = f"{v['controller_name']}/commands"
        self.cmd_guard = self.managed_input(topic, self._on_commands, COMMAND_QOS)
        self.managed("service", self.create_service(Trigger, "~/reset", self._on_reset))
        self.armed = v["autostart"]
        self.timing = TimerStats(1.0 / self.rate)
        self._new_episode()
        self.get_logger().info(
            f"{built.path.name}: joints {built.names}, commands {built.joints} "
            f"({built.interface}) on {self.cmd_guard.topic}, limits {built.limits.tolist()}, "
            f"{self.rate} Hz x {built.substeps} substeps, lockstep={self.lockstep}")

    def start(self) -> None:
        if self.lockstep:
            self.active_timer(min(0.02, self.params.values["lockstep_timeout"]), self._watchdog)
        else:
            self.active_timer(1.0 / self.rate, self._tick)
        if self.started and not self.done:
            self.last_publish = -1e9   # resume: re-send the sample we stopped at

    def on_params(self, values: dict, built) -> None:
        pass   # q0 and qd0 are read at the next episode; the rest is read-only

    # -- episode -----------------------------------------------------------------------------
    def _new_episode(self) -> None:
        v = self.params.values
        self.robot.reset(v["q0"], v["qd0"])
        self.k = 0
        self.started = self.done = self.final_sent = False
        self.start_ns = 0
        self.last_publish = -1e9
        self.wall0: Optional[float] = None
        self.commands = 0
        self.timing.reset()
        duration = v["duration"]
        self.last_k: Optional[int] = round(duration * self.rate) if duration > 0 else None
        self._bad_qacc = self.robot.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
        self.health.set_state(DiagnosticStatus.OK, "running")

    def _on_reset(self, request, response):
        self.armed = True
        self._new_episode()
        self.health.event("reset", "episode restarted at t = 0 (service)")
        response.success = True
        response.message = f"{SIM} reset: a new episode from q0, qd0"
        return response

    @property
    def t(self) -> float:
        return stamp_offset_ns(self.k, self.rate) / 1e9

    def _ready(self) -> bool:
        """Armed, a commanding publisher and every joint_states reader matched."""
        if not self.armed:
            return False
        readers = self.count_subscribers(self.pub_js.topic_name)
        return (self.cmd_guard.subscription.get_publisher_count() > 0 and readers > 0
                and self.pub_js.get_subscription_count() >= readers)

    def _begin(self) -> None:
        self.started = True
        self.start_ns = self.get_clock().now().nanoseconds
        self.wall0 = time.monotonic()

    def _publish_sample(self) -> None:
        r = self.robot
        stamp = self.start_ns + stamp_offset_ns(self.k, self.rate)
        msg = JointState(name=r.names, position=r.positions(), velocity=r.velocities(),
                         effort=r.efforts())
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        self.pub_js.publish(msg)
        if self.pub_clock is not None and self.pub_clock.get_subscription_count():
            self.pub_clock.publish(ClockMsg(clock=Time(nanoseconds=stamp).to_msg()))
        self.pub_status.publish(self.t, [float(self.k), float(self.done)] + r.command())
        self.last_publish = time.monotonic()

    def advance(self) -> None:
        """One period of real time: publish sample k, then step to k + 1 with the latest
        command held (the call a wall clock makes at ``rate_hz``).
        """
        if self.done:
            if not self.final_sent:
                self.final_sent = True
                self._publish_sample()
            return
        self._publish_sample()
        self._step()

    def _step(self) -> None:
        """Step one period; finish the episode at ``duration`` or on a diverged state."""
        r = self.robot
        r.step()
        bad = r.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
        if bad != self._bad_qacc or not r.finite():
            self._bad_qacc = bad
            self.done = True
            self.health.event("simulation_diverged", f"MuJoCo's state diverged after t = "
                                                     f"{self.t} (command {r.command()})")
            self.health.set_state(DiagnosticStatus.ERROR, f"MuJoCo's state diverged after "
                                  f"t = {self.t}: episode stopped")
            return
        self.k += 1
        if self.last_k is not None and self.k >= self.last_k:
            self.done = True
            self.health.set_state(DiagnosticStatus.OK, f"episode finished at t = {self.t} "
                                                       "(duration reached); holding until "
                                                       "~/reset")

    def _watchdog(self) -> None:
        """Lockstep: start once the bridge is there, re-publish a sample nobody answered."""
        if not self.started:
            if self._ready():
                self._begin()
                self._publish_sample()
            return
        if self.done:
            return
        if time.monotonic() - self.last_publish >= self.params.values["lockstep_timeout"]:
            self.health.event("republish", f"no command for t = {self.t}; sample re-sent")
            self._publish_sample()

    def _tick(self) -> None:
        """Real time: the timer's call."""
        if not self.started:
            if not self._ready():
                return
            self._begin()
        self.timing.tick(time.monotonic())
        self.advance()

    def _on_commands(self, msg: Float64MultiArray) -> None:
        r = self.robot
        try:
            hit = r.apply(msg.data)
        except ValueError as exc:
            cause = "length" if "values for" in str(exc) else "non_finite"
            self.health.drop(f"commands:{cause}", str(exc))
            return
        self.commands += 1
        if any(hit):
            clamped = [j for j, h in zip(r.joints, hit) if h]
            self.health.event("clamped", f"command of {clamped} clamped to the actuator range")
        if self.lockstep and self.started and not self.done:
            self._step()
            self._publish_sample()

    def diagnostics(self):
        r = self.robot
        values = [("t", self.t), ("k", self.k), ("done", self.done), ("model", r.path.name),
                  ("interface", r.interface), ("commands_topic", self.cmd_guard.topic),
                  ("commands_received", self.commands), ("command", r.command())]
        values += [(f"clamped.{j}", c) for j, c in zip(r.joints, r.clamped)]
        if not self.lockstep:
            values += self.timing.values()
            if self.started and self.k:
                wall = time.monotonic() - self.wall0
                values.append(("real_time_factor", f"{self.t / max(wall, 1e-9):.4g}"))
        return values


def main(argv=None) -> int:
    """Run the simulator (``ros2 run pt_mujoco_sim mujoco_sim_node``)."""
    return run_node(MujocoSimNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())

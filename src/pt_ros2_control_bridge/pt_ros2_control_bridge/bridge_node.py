"""``bridge_node``: one ros2_control joint as the loop's ``state``, ``control`` as its command.

Subscribes ``joint_states`` (``sensor_msgs/JointState``, from ros2_control's
``joint_state_broadcaster``), picks the joint ``joint.name`` and publishes ``state``
("t,x1" or "t,x1,x2": :class:`pt_core.joint.JointMap`; t from the message's header stamp,
relative to the episode's first sample, :class:`pt_core.joint.JointStateReader`).
Subscribes ``control`` ("t,u", the controller's) and publishes the forward command
controller's ``<controller_name>/commands`` (``std_msgs/Float64MultiArray``, no layout: one
value per joint of ``joints`` in that order, J u (n = 2, effort) or u (n = 1, velocity) for
``joint.name``, 0 for the others).  ``~/status`` ("t,u,command,zeroed"), ``/diagnostics``;
``~/reset`` (std_srvs/Trigger): the next joint sample is t = 0 of a new episode.

Never a wrong command: a joint_states message that cannot give the joint's state (joint
missing or twice, no or too few positions / velocities, NaN or Inf in them, no stamp, a
stamp not after the last one) is dropped and counted by cause on ``/diagnostics``
(``dropped.joint_states:<cause>``) and the command is set to 0 at once, and stays 0 until a
valid sample comes; while no valid sample came for ``joint_timeout`` or no control for
``control_timeout`` (wall clock) the command is 0, re-sent every :data:`WATCHDOG_S`
(events ``stale_joint`` / ``stale_control``).  A control with a sample time the bridge has
not published yet (``control:unknown_time``) or malformed is dropped; the command is never
NaN or Inf.  Deactivation and shutdown send 0 once.

Lifecycle (:mod:`pt_ros_common.lifecycle`) as for the other nodes.
"""

from __future__ import annotations

from pt_ros_common import signals  # noqa: F401  first: SIGINT while importing is no traceback

import time  # noqa: E402
from typing import Optional  # noqa: E402

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from pt_core.joint import BRIDGE, JointStateReader, Rejected, build_joint_map  # noqa: E402
from pt_ros_common.lifecycle import ManagedNode  # noqa: E402
from pt_ros_common.messages import field_labels  # noqa: E402
from pt_ros_common.node_main import run_node  # noqa: E402
from pt_ros_common.qos import COMMAND_QOS, STATUS_QOS, data_qos  # noqa: E402

STATUS_LABELS = ["t", "u", "command", "zeroed"]
#: Period (wall-clock s) of the watchdog that sends the zero command while an input is stale.
WATCHDOG_S = 0.01


class BridgeNode(ManagedNode):
    """Joint state in, forward command out (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__(BRIDGE, BRIDGE, build_joint_map)
        self.map = None
        self.reader: Optional[JointStateReader] = None

    # -- lifecycle ---------------------------------------------------------------------------
    def setup(self, built) -> None:
        v = self.params.values
        self.map = built
        self.reader = JointStateReader(built)
        qos = data_qos(self.params.deployment["qos.reliability"])
        self.pub_state = self.managed_publisher("state", field_labels("x", built.n), qos)
        self.pub_status = self.managed_publisher("~/status", STATUS_LABELS, STATUS_QOS,
                                                 watch=False)
        self.pub_cmd = self.managed_lifecycle_publisher(Float64MultiArray, built.commands_topic,
                                                        COMMAND_QOS)
        self.managed_input("joint_states", self._on_joint_states, COMMAND_QOS,
                           msg_type=JointState)
        self.managed_input("control", self._on_control, qos)
        self.managed("service", self.create_service(Trigger, "~/reset", self._on_reset))
        self._new_episode()
        self.get_logger().info(
            f"joint {built.joint!r} of {built.joints} ({built.interface}, n = {built.n}, "
            f"J = {built.inertia}) -> {self.pub_cmd.topic_name}; timeouts joint "
            f"{v['joint_timeout']} s, control {v['control_timeout']} s")

    def start(self) -> None:
        self.last_joint_rx = self.last_control_rx = time.monotonic()
        self.active_timer(WATCHDOG_S, self._watchdog)

    def stop(self) -> None:
        """Command 0 once, then silence."""
        self._send_zero("deactivated")

    def on_params(self, values: dict, built) -> None:
        pass   # the timeouts are read at each use; the rest is read-only

    # -- episode -----------------------------------------------------------------------------
    def _new_episode(self) -> None:
        self.reader.reset()
        self.last_t: Optional[float] = None          # of the last state published
        self.last_control_t: Optional[float] = None
        self.joint_ok = False                          # the last joint_states message was valid
        self.zero_reason: Optional[str] = "no joint state yet"
        self.last_joint_rx = self.last_control_rx = time.monotonic()
        self.u = 0.0
        self.command = 0.0

    def _on_reset(self, request, response):
        self._new_episode()
        self._send_zero("reset")
        self.health.event("reset", "new episode: the next joint sample is t = 0")
        response.success = True
        response.message = "bridge reset: the next joint_states sample is t = 0"
        return response

    # -- inputs ------------------------------------------------------------------------------
    def _on_joint_states(self, msg: JointState) -> None:
        stamp = msg.header.stamp
        try:
            t, x = self.reader.read(stamp.sec * 1_000_000_000 + stamp.nanosec, msg.name,
                                    msg.position, msg.velocity)
        except Rejected as exc:
            self.health.drop(f"joint_states:{exc.cause}", str(exc))
            self.joint_ok = False
            self._send_zero(f"joint_states:{exc.cause}")
            return
        self.joint_ok = True
        self.last_joint_rx = time.monotonic()
        self.last_t = t
        self.pub_state.publish(t, x)

    def _on_control(self, msg: Float64MultiArray) -> None:
        res = self.health.accept(msg, ["t", "u"], "control", self.last_control_t)
        if res is None:
            return
        t, (u,) = res
        if self.last_t is None or t > self.last_t:
            self.health.drop("control:unknown_time", f"control for t = {t}; the last state "
                                                     f"published was t = {self.last_t}")
            return
        self.last_control_t = t
        self.last_control_rx = time.monotonic()
        zeroed = self._zero_reason() is not None   # the control is known, not passed on
        self._publish(t, u, self.map.zeros() if zeroed else self.map.command(u), zeroed)

    # -- outputs -----------------------------------------------------------------------------
    def _zero_reason(self) -> Optional[str]:
        """Why the command must be 0 now (None: the control may pass)."""
        v = self.params.values
        now = time.monotonic()
        if not self.joint_ok:
            return self.zero_reason or "last joint sample invalid"
        if now - self.last_joint_rx > v["joint_timeout"]:
            return "stale_joint"
        if now - self.last_control_rx > v["control_timeout"]:
            return "stale_control"
        return None

    def _watchdog(self) -> None:
        """Every WATCHDOG_S: the zero command while the joint or the control is stale."""
        reason = self._zero_reason()
        if reason in ("stale_joint", "stale_control"):
            if self.zero_reason != reason:
                self.health.event(reason, f"no valid {reason[6:]} for > "
                                          f"{self.params.values[reason[6:] + '_timeout']} s; "
                                          "command 0")
                self.health.set_state(DiagnosticStatus.WARN, f"{reason}: command 0")
            self._send_zero(reason)
        elif reason is None and self.zero_reason is not None:
            self.health.event("inputs_fresh", "joint and control fresh again")
            self.health.set_state(DiagnosticStatus.OK, "running")
            self.zero_reason = None

    def _send_zero(self, reason: str) -> None:
        """Command 0 now (stamped in ~/status with the last state's time)."""
        if reason.startswith("joint_states:"):
            self.zero_reason = "last joint sample invalid"
        elif reason in ("stale_joint", "stale_control"):
            self.zero_reason = reason
        t = self.last_t if self.last_t is not None else 0.0
        self._publish(t, 0.0, self.map.zeros(), zeroed=True)

    def _publish(self, t: float, u: float, data: list[float], zeroed: bool) -> None:
        if not self.active:
            return   # a lifecycle publisher sends nothing while inactive
        self.u, self.command = u, data[self.map.index]
        self.pub_cmd.publish(Float64MultiArray(data=data))
        self.pub_status.publish(t, [u, self.command, float(zeroed)])

    def diagnostics(self):
        return [("t", self.last_t), ("joint", self.map.joint), ("u", self.u),
                ("command", self.command), ("zeroed", self.zero_reason or "no"),
                ("commands_topic", self.pub_cmd.topic_name)]


def main(argv=None) -> int:
    """Run the bridge (``ros2 run pt_ros2_control_bridge bridge_node``)."""
    return run_node(BridgeNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())

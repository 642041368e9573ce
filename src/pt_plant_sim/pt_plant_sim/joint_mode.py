"""The plant simulator as a ros2_control robot of one joint (``interface: joint``).

Instead of ``state`` / ``output`` / ``control`` the plant then offers what a ros2_control
robot with a ``joint_state_broadcaster`` and a forward command controller offers:

* ``joint_states`` (``sensor_msgs/JointState``) at every sample: every joint of ``joints``
  (the joints other than ``joint.name`` stand still at 0), position and velocity (and the
  effort J u for n = 2, :meth:`pt_core.joint.JointMap.joint_values`), stamped with the ROS
  clock at the episode start plus the sample time t_k (the time the sample is of);
* ``<controller_name>/commands`` (``std_msgs/Float64MultiArray``), applied the way
  ``forward_command_controller`` applies it: ``data`` must hold one finite value per joint
  (otherwise the message is dropped and counted, ``dropped.commands:length`` /
  ``commands:non_finite``), its layout is ignored, and the latest valid command is held until
  the next one (0 before the first).  u = effort / J (n = 2) or the velocity (n = 1).

:class:`JointInterface` holds this, with the protocol of
:class:`pt_plant_sim.canonical_mode.PlantInterface` that :class:`pt_plant_sim.plant_node.PlantNode`
calls.  Only in real time (``lockstep: false``, a rule of pt_core).
"""

from __future__ import annotations

from typing import Optional

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from pt_core.joint import JointMap, Rejected
from pt_ros_common.qos import COMMAND_QOS
from pt_ros_common.realtime import Latest

__all__ = ["JointInterface"]


class JointInterface:
    """``joint_states`` out, ``<controller>/commands`` in, for a :class:`PlantNode`.

    Parameters
    ----------
    node : pt_plant_sim.plant_node.PlantNode
        The configured plant node (its ``k``, ``x``, ``u``, ``rate``, ``health``).
    jmap : pt_core.joint.JointMap
    """

    def __init__(self, node, jmap: JointMap) -> None:
        self.node = node
        self.map = jmap
        self.a = list(node.params.values["system.a"])
        self.pub = node.managed_lifecycle_publisher(JointState, "joint_states", COMMAND_QOS)
        self.guard = node.managed_input(jmap.commands_topic, self._on_commands, COMMAND_QOS)
        # the newest command's u, from the executor's thread to the plant's clock thread
        self.command = Latest(0.0)              # no command yet: the hardware gets nothing
        self.commands = 0
        self.start_ns: Optional[int] = None

    def reset(self) -> None:
        """A new episode: its first sample sets the stamps' origin again."""

    def ready(self) -> bool:
        """A commanding publisher and a joint_states reader, all matched (else wait)."""
        node = self.node
        commands = self.guard.subscription.get_publisher_count()
        readers = node.count_subscribers(self.pub.topic_name)
        return commands > 0 and readers > 0 and self.pub.get_subscription_count() >= readers

    def held_control(self, now: float) -> float:
        """u of the latest valid command (held, as a forward command controller does)."""
        return self.command.get()

    def caught_up_control(self, t: float) -> float:
        """The held command also over the periods a late tick missed (``t``: the period's)."""
        return self.command.get()

    def publish_sample(self, u: Optional[float] = None) -> None:
        """``joint_states`` of sample k (stamped start + t_k; the effort of ``u``, the command
        held from this sample on, default the last one applied).
        """
        node = self.node
        if node.k == 0 or self.start_ns is None:
            self.start_ns = node.get_clock().now().nanoseconds - round(node.t * 1e9)
        pos, vel, eff = self.map.joint_values(node.x, node.u if u is None else u, self.a)
        stamp_ns = self.start_ns + round(node.k * 1e9 / node.rate)
        msg = JointState(name=self.map.joints, position=pos, velocity=vel, effort=eff)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        self.pub.publish(msg)

    def _on_commands(self, msg: Float64MultiArray) -> None:
        try:
            u = self.map.control(msg.data)
        except Rejected as exc:
            self.node.health.drop(f"commands:{exc.cause}", str(exc))
            return
        self.command.put(u)
        self.commands += 1

    def diagnostics(self) -> list[tuple[str, object]]:
        """Values for the plant's /diagnostics."""
        return [("interface", "joint"), ("commands_topic", self.guard.topic),
                ("commands_received", self.commands), ("command_u", self.command.get())]

"""``bridge_node``: ros2_control joints as the loop's ``state``, ``control`` as their command.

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

**Every joint** (``controlled_joints``, :class:`pt_core.robot.Chains`): each listed joint is
a chain of its own, its state on ``<joint>/state`` and its control from ``<joint>/control``
(one controller per joint, e.g. ``/joint1/controller``); the command vector holds every
chain's command.  In lockstep (``lockstep: true``, a simulator that waits) the bridge
answers each joint sample exactly once, when every chain's control of that sample time has
come (a sample received again is a retransmission: its states are re-sent if it is not
answered yet), and the wall-clock timeouts do not apply; in real time each control is sent
at once with every chain's latest.  **Computed torque** (``dynamics.model``): the command is
tau = M(q) u + c(q, q') of :class:`pt_mujoco_sim.dynamics.InverseDynamics` at the sample's
q, q' of every joint of the model.  **Limits** (:class:`pt_core.robot.CommandLimits`): each
value is clamped to ``joint.effort_limit`` / the model's range (``clamped.<joint>``), and the
divergence guard commands 0, with ERROR on ``/diagnostics`` naming the joint and the cause,
until ``~/reset``.

Lifecycle (:mod:`pt_ros_common.lifecycle`) as for the other nodes.
"""

from __future__ import annotations

from pt_ros_common import signals  # noqa: F401  first: SIGINT while importing is no traceback

import functools  # noqa: E402
import time  # noqa: E402
from typing import Optional  # noqa: E402

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from pt_core.joint import BRIDGE, JointStateReader, Rejected  # noqa: E402
from pt_core.robot import build_bridge, joint_vector  # noqa: E402
from pt_ros_common.lifecycle import ManagedNode  # noqa: E402
from pt_ros_common.messages import field_labels  # noqa: E402
from pt_ros_common.node_main import run_node  # noqa: E402
from pt_ros_common.qos import COMMAND_QOS, STATUS_QOS, data_qos  # noqa: E402

#: Period (wall-clock s) of the watchdog that sends the zero command while an input is stale.
WATCHDOG_S = 0.01


class BridgeNode(ManagedNode):
    """Joint states in, forward command out (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__(BRIDGE, BRIDGE, self._build)
        self.chains = None
        self._models: dict = {}

    def _build(self, p):
        """``(chains, limits, dynamics)``; the model (``dynamics.model``) is loaded once."""
        chains, limits = build_bridge(p)
        if not p["dynamics.model"]:
            return chains, limits, None
        key = (p["dynamics.model"], tuple(p["joints"]))
        if key not in self._models:
            from pt_mujoco_sim.dynamics import InverseDynamics
            self._models[key] = InverseDynamics(*key)
        from pt_mujoco_sim.dynamics import bridge_limits
        return chains, bridge_limits(p, self._models[key]), self._models[key]

    # -- lifecycle ---------------------------------------------------------------------------
    def setup(self, built) -> None:
        v = self.params.values
        self.chains, self.limits, self.dyn = built
        ch = self.chains
        self.lockstep = v["lockstep"]
        self.readers = [JointStateReader(m) for m in ch.maps]
        qos = data_qos(self.params.deployment["qos.reliability"])
        self.pub_state = [self.managed_publisher(ch.topic(i, "state"), field_labels("x", ch.n),
                                                 qos) for i in range(len(ch.maps))]
        labels = ["t", "u", "command", "zeroed"] if ch.single else (
            ["t"] + [f"u.{j}" for j in ch.names] + [f"command.{j}" for j in ch.joints]
            + ["zeroed"])
        self.pub_status = self.managed_publisher("~/status", labels, STATUS_QOS, watch=False)
        self.pub_cmd = self.managed_lifecycle_publisher(Float64MultiArray, ch.commands_topic,
                                                        COMMAND_QOS)
        self.managed_input("joint_states", self._on_joint_states, COMMAND_QOS,
                           msg_type=JointState)
        for i in range(len(ch.maps)):
            self.managed_input(ch.topic(i, "control"), functools.partial(self._on_control, i),
                               qos)
        self.managed("service", self.create_service(Trigger, "~/reset", self._on_reset))
        self._new_episode()
        limits = dict(zip(ch.joints, self.limits.limits))
        self.get_logger().info(
            f"joints {ch.names} of {ch.joints} ({ch.interface}, n = {ch.n}, "
            + (f"computed torque of {v['dynamics.model']}" if self.dyn else
               f"J = {[m.inertia for m in ch.maps]}")
            + f") -> {self.pub_cmd.topic_name}; limits {limits}; lockstep={self.lockstep}; "
            f"timeouts joint {v['joint_timeout']} s, control {v['control_timeout']} s")
        if all(lim == float("inf") for lim in self.limits.limits):
            self.get_logger().warning("no joint.effort_limit and no dynamics.model: the "
                                      "commands are not limited")
        if self.lockstep:
            self.get_logger().warning("lockstep: true: one command per joint sample, no "
                                      "joint_timeout / control_timeout (a simulator that "
                                      "waits, as mujoco_sim's lockstep); a robot needs "
                                      "lockstep: false")

    def start(self) -> None:
        self.last_joint_rx = self.last_control_rx = time.monotonic()
        if not self.lockstep:
            self.active_timer(WATCHDOG_S, self._watchdog)

    def stop(self) -> None:
        """Command 0 once, then silence."""
        self._send_zero("deactivated")

    def on_params(self, values: dict, built) -> None:
        # the timeouts are read at each use; the guard's settings from now on
        self.limits.saturated_time = built[1].saturated_time
        self.limits.command_ratio = built[1].command_ratio
        self.limits.limits = built[1].limits

    # -- episode -----------------------------------------------------------------------------
    def _new_episode(self) -> None:
        for reader in self.readers:
            reader.reset()
        m = len(self.chains.maps)
        self.last_t: Optional[float] = None          # of the last state published
        self.last_ns: Optional[int] = None
        self.last_control_t: list[Optional[float]] = [None] * m
        self.answered: Optional[float] = None          # lockstep: the last sample answered
        self.pending: dict[int, float] = {}            # lockstep: controls of last_t so far
        self.joint_ok = False                          # the last joint_states message was valid
        self.zero_reason: Optional[str] = "no joint state yet"
        self.last_joint_rx = self.last_control_rx = time.monotonic()
        self.q = self.qd = None
        self.u = [0.0] * m
        self.x: list = []
        self.command = self.limits.zeros()
        self.limits.reset()
        self.health.clear("guard")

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
        ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        if self.lockstep and ns == self.last_ns and self.joint_ok:
            # a simulator's retransmission: ask again unless the sample has its answer
            if self.answered != self.last_t:
                for pub, x in zip(self.pub_state, self.x):
                    pub.publish(self.last_t, x)
            self.health.event("retransmission", f"joint sample t = {self.last_t} again")
            return
        try:
            read = [r.read(ns, msg.name, msg.position, msg.velocity) for r in self.readers]
            if self.dyn is not None:
                self.q = joint_vector(msg.name, msg.position, self.dyn.names, "position")
                self.qd = joint_vector(msg.name, msg.velocity, self.dyn.names, "velocity")
        except Rejected as exc:
            self.health.drop(f"joint_states:{exc.cause}", str(exc))
            self.joint_ok = False
            self._send_zero(f"joint_states:{exc.cause}")
            return
        self.joint_ok = True
        self.last_joint_rx = time.monotonic()
        self.last_t, self.last_ns = read[0][0], ns
        self.x = [x for _, x in read]
        self.pending = {}
        for pub, (t, x) in zip(self.pub_state, read):
            pub.publish(t, x)

    def _on_control(self, i: int, msg: Float64MultiArray) -> None:
        topic = self.chains.topic(i, "control")
        res = self.health.accept(msg, ["t", "u"], topic, self.last_control_t[i])
        if res is None:
            return
        t, (u,) = res
        if self.last_t is None or t > self.last_t:
            self.health.drop(f"{topic}:unknown_time", f"control for t = {t}; the last state "
                                                      f"published was t = {self.last_t}")
            return
        self.last_control_t[i] = t
        self.last_control_rx = time.monotonic()
        if not self.lockstep:
            self.u[i] = u
            self._send(t)
            return
        if t != self.last_t or self.answered == t:
            return   # the answer to a retransmitted sample that has its command already
        self.pending[i] = u
        if len(self.pending) == len(self.chains.maps):
            self.u = [self.pending[k] for k in range(len(self.chains.maps))]
            self.answered = t
            self._send(t)

    # -- outputs -----------------------------------------------------------------------------
    def _zero_reason(self) -> Optional[str]:
        """Why the command must be 0 now (None: the control may pass)."""
        v = self.params.values
        now = time.monotonic()
        if self.limits.tripped is not None:
            return "divergence guard"
        if not self.joint_ok:
            return self.zero_reason or "last joint sample invalid"
        if self.lockstep:
            return None   # the simulator waits for this command: no wall-clock timeouts
        if now - self.last_joint_rx > v["joint_timeout"]:
            return "stale_joint"
        if now - self.last_control_rx > v["control_timeout"]:
            return "stale_control"
        return None

    def _send(self, t: float) -> None:
        """The command of sample time ``t`` from every chain's u (the control is known and
        shown in ``~/status`` even when it is not passed on).
        """
        zeroed = self._zero_reason() is not None
        if zeroed:
            data = self.limits.zeros()
        else:
            if self.dyn is not None:
                tau = self.dyn.torque(self.q, self.qd,
                                      self.chains.accelerations(self.u, self.dyn.names))
                tau = tau.tolist()
            else:
                tau = self.chains.command(self.u)
            data = self.limits.apply(t, tau)
            if self.limits.tripped is not None:
                self._trip()
                zeroed = True
        self._publish(t, data, zeroed)

    def _trip(self) -> None:
        why = self.limits.tripped
        self.health.event("divergence_guard", why)
        self.health.alarm("guard", f"divergence guard: {why}; every command 0 until ~/reset")
        self.get_logger().error(f"divergence guard: {why}; every command 0 until ~/reset")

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
        self._publish(t, self.limits.zeros(), zeroed=True, u=[0.0] * len(self.chains.maps))

    def _publish(self, t: float, data: list[float], zeroed: bool,
                 u: Optional[list[float]] = None) -> None:
        if not self.active:
            return   # a lifecycle publisher sends nothing while inactive
        u = self.u if u is None else u
        self.command = data
        self.pub_cmd.publish(Float64MultiArray(data=data))
        ch = self.chains
        if ch.single:
            self.pub_status.publish(t, [u[0], data[ch.maps[0].index], float(zeroed)])
        else:
            self.pub_status.publish(t, list(u) + list(data) + [float(zeroed)])

    def diagnostics(self):
        ch = self.chains
        values = [("t", self.last_t)]
        if ch.single:
            values += [("joint", ch.names[0]), ("u", self.u[0]),
                       ("command", self.command[ch.maps[0].index])]
        else:
            values += [("joints", ch.names), ("u", self.u), ("command", self.command)]
        values += [("zeroed", self.zero_reason or "no"),
                   ("commands_topic", self.pub_cmd.topic_name),
                   ("dynamics", self.params.values["dynamics.model"] or "none"),
                   ("guard", self.limits.tripped or "ok")]
        values += [(f"clamped.{j}", c) for j, c in self.limits.clamped.items()]
        return values


def main(argv=None) -> int:
    """Run the bridge (``ros2 run pt_ros2_control_bridge bridge_node``)."""
    return run_node(BridgeNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())

"""One robot joint as the canonical-form state, and a forward command controller's command.

ros2_control drives a joint through two interfaces: the ``joint_state_broadcaster`` reports
each joint's position and velocity (``sensor_msgs/JointState``: parallel arrays ``name``,
``position``, ``velocity``, ``effort`` and a header stamp), and a forward command controller
(``forward_command_controller``: ``effort_controllers/JointGroupEffortController``,
``velocity_controllers/JointGroupVelocityController``) writes ``data[i]`` of a
``std_msgs/Float64MultiArray`` to its i-th configured joint, refusing a ``data`` whose length
is not its number of joints.  The mapping to the canonical form x_i' = x_(i+1),
x_n' = a.x + u of eq. (1):

* **n = 2, effort-controlled joint** with inertia J (J q'' = tau + J a.x, e.g. a = [0, -b/J]
  for viscous friction b): x1 = q, x2 = q', u = tau / J, so the command is tau = J u;
* **n = 1, velocity-controlled joint**: x1 = q, the command is the velocity q' = u (a = [0]
  for an ideal velocity loop).

:class:`JointMap` does that mapping (both ways: the bridge turns u into the command vector,
the plant simulator's joint mode a command vector into u), :class:`JointStateReader` picks the
joint out of a JointState, checks it and turns its stamp into the sample time since the
episode start.  The parameters are declared here once: :data:`PLANT_PARAMS` (the plant's
``interface`` and its joint) and :data:`BRIDGE_PARAMS` (the bridge node's); the nodes get
them through :func:`pt_core.nodes.node_specs`.  Nothing here knows ROS.
"""

from __future__ import annotations

import math
import re
from typing import Any, Mapping, Optional, Sequence

from .params import ParamSpec, doc_default

__all__ = ["INTERFACE", "JOINTS", "JOINT_NAME", "JOINT_INERTIA", "CONTROLLER_NAME",
           "JOINT_TIMEOUT", "BRIDGE_CONTROL_TIMEOUT", "PLANT_PARAMS", "BRIDGE_PARAMS",
           "BRIDGE", "JointMap", "JointStateReader", "Rejected", "build_joint_map",
           "check_plant_interface", "check_robot_loop"]

#: The name (and parameter-file section) of the bridge node.
BRIDGE = "ros2_control_bridge"
#: Orders a single joint can be: 1 (velocity-controlled), 2 (effort-controlled).
ORDERS = (1, 2)
_NAME = re.compile(r"^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$")


@doc_default("effort_controller (n = 2), velocity_controller (n = 1)")
def _default_controller(n: int) -> str:
    return "velocity_controller" if n == 1 else "effort_controller"


INTERFACE = ParamSpec(
    "interface", "string", "state",
    "state: publish state/output, apply control (the loop's topics) | joint: behave as a "
    "ros2_control robot of one simulated joint: publish joint_states (stamped with the ROS "
    "clock at the sample times) and apply {controller_name}/commands the way a forward "
    "command controller does (the latest valid command is held; n = 1 or 2; real time only; "
    "no /clock; control_timeout and stale_control do not apply).",
    read_only=True, choices=("state", "joint"))
JOINTS = ParamSpec(
    "joints", "string_array", ["joint1"],
    "Joints of the forward command controller, in its order (its 'joints' parameter): the "
    "command has one value per joint, and the plant's joint mode publishes them all in "
    "joint_states (the joints other than joint.name stand still at 0).", read_only=True)
JOINT_NAME = ParamSpec("joint.name", "string", "joint1",
                       "The joint that is the controlled system (one of joints).",
                       read_only=True)
JOINT_INERTIA = ParamSpec(
    "joint.inertia", "double", 1.0,
    "Inertia J of an effort-controlled joint (n = 2): command effort = J u, u = effort / J "
    "(kg m^2, or kg for a prismatic joint); unused for n = 1.", read_only=True, lo=0.0,
    hi=1e6, lo_open=True)
CONTROLLER_NAME = ParamSpec(
    "controller_name", "string", _default_controller,
    "Name of the forward command controller (its topic is {controller_name}/commands).",
    read_only=True)
JOINT_TIMEOUT = ParamSpec(
    "joint_timeout", "double", 0.1,
    "Command 0 when no valid joint_states sample of joint.name came for this long "
    "(wall-clock s).", lo=0.001, hi=3600.0)
BRIDGE_CONTROL_TIMEOUT = ParamSpec(
    "control_timeout", "double", 0.1,
    "Command 0 when no valid control came for this long (wall-clock s).", lo=0.001, hi=3600.0)

#: The plant simulator's joint mode.
PLANT_PARAMS: tuple[ParamSpec, ...] = (INTERFACE, JOINTS, JOINT_NAME, JOINT_INERTIA,
                                       CONTROLLER_NAME)
#: The bridge node's own parameters (besides the common ones).
BRIDGE_PARAMS: tuple[ParamSpec, ...] = (JOINTS, JOINT_NAME, JOINT_INERTIA, CONTROLLER_NAME,
                                        JOINT_TIMEOUT, BRIDGE_CONTROL_TIMEOUT)


class Rejected(ValueError):
    """An input the joint interface refuses; ``cause`` names the rule (for /diagnostics)."""

    def __init__(self, cause: str, detail: str) -> None:
        super().__init__(f"{cause}: {detail}")
        self.cause = cause


class JointMap:
    """The canonical-form state of one joint and the command vector of its controller.

    Parameters
    ----------
    n : {1, 2}
        1: velocity-controlled joint; 2: effort-controlled joint.
    joints : sequence of str
        The controller's joints, in its order (unique, non-empty).
    joint : str
        The controlled joint (one of ``joints``).
    inertia : float
        J of the effort-controlled joint (n = 2).
    controller_name : str
        The forward command controller's name.

    Raises
    ------
    ValueError
        Naming the parameter and the rule.
    """

    def __init__(self, n: int, joints: Sequence[str], joint: str, inertia: float = 1.0,
                 controller_name: Optional[str] = None) -> None:
        if n not in ORDERS:
            raise ValueError(f"order: a ros2_control joint is n = 1 (velocity-controlled) or "
                             f"n = 2 (effort-controlled), got {n}")
        joints = JOINTS.check(joints)
        if not joints or any(not j for j in joints):
            raise ValueError(f"joints: must be a non-empty list of non-empty names, got {joints}")
        if len(set(joints)) != len(joints):
            raise ValueError(f"joints: names must be unique, got {joints}")
        joint = JOINT_NAME.check(joint)
        if joint not in joints:
            raise ValueError(f"joint.name: must be one of joints {joints}, got {joint!r}")
        self.n = n
        self.joints = list(joints)
        self.joint = joint
        self.index = self.joints.index(joint)
        self.inertia = JOINT_INERTIA.check(inertia)
        name = CONTROLLER_NAME.check(controller_name or _default_controller(n))
        if not _NAME.match(name):
            raise ValueError(f"controller_name: must be a ROS name (letters, digits, _ and /,"
                             f" not starting with a digit), got {name!r}")
        self.controller_name = name
        self._scale = self.inertia if n == 2 else 1.0

    @property
    def commands_topic(self) -> str:
        """``<controller_name>/commands``, the forward command controller's input."""
        return f"{self.controller_name}/commands"

    @property
    def interface(self) -> str:
        """The command interface of the joint: ``effort`` (n = 2) or ``velocity`` (n = 1)."""
        return "effort" if self.n == 2 else "velocity"

    # -- bridge side: u -> command, JointState -> x ---------------------------------------
    def command(self, u: float) -> list[float]:
        """The controller's ``data``: J u (n = 2) or u (n = 1) for the joint, 0 for the others.

        A non-finite u or product gives all zeros (never NaN or Inf on the wire).
        """
        value = self._scale * u
        data = [0.0] * len(self.joints)
        if math.isfinite(value):
            data[self.index] = float(value)
        return data

    def zeros(self) -> list[float]:
        """The safe command: 0 for every joint."""
        return [0.0] * len(self.joints)

    def state(self, position: float, velocity: float) -> list[float]:
        """x = [q, q'] (n = 2) or [q] (n = 1)."""
        return [position, velocity] if self.n == 2 else [position]

    # -- plant side: command -> u, x -> JointState ----------------------------------------
    def control(self, data: Sequence[float]) -> float:
        """u from a command vector, as a forward command controller checks it.

        Raises
        ------
        Rejected
            ``length`` (not one value per joint), ``non_finite`` (NaN or Inf anywhere).
        """
        data = list(data)
        if len(data) != len(self.joints):
            raise Rejected("length", f"{len(data)} values for the {len(self.joints)} joints "
                                     f"{self.joints}")
        if not all(math.isfinite(v) for v in data):
            raise Rejected("non_finite", f"NaN or Inf in {data}")
        return data[self.index] / self._scale

    def joint_values(self, x: Sequence[float], u: float,
                     a: Sequence[float]) -> tuple[list[float], list[float], list[float]]:
        """``(position, velocity, effort)`` of every joint for the state x under control u.

        The joint's velocity is x2 (n = 2) or x1' = a1 x1 + u (n = 1); its effort J u
        (n = 2, empty for n = 1); the other joints are at rest at 0.
        """
        m = len(self.joints)
        pos, vel = [0.0] * m, [0.0] * m
        pos[self.index] = float(x[0])
        vel[self.index] = float(x[1]) if self.n == 2 else float(a[0] * x[0] + u)
        effort = []
        if self.n == 2:
            effort = [0.0] * m
            effort[self.index] = float(self.inertia * u)
        return pos, vel, effort


class JointStateReader:
    """Picks the joint out of JointState samples and gives ``(t, x)`` on the episode's clock.

    The sample time is the stamp minus the stamp of the episode's first accepted sample
    (exact in integer nanoseconds, then seconds): t = 0 at the first sample, as the loop's
    other topics count.  :meth:`reset` begins a new episode at the next sample.

    Parameters
    ----------
    jmap : JointMap
    """

    def __init__(self, jmap: JointMap) -> None:
        self.map = jmap
        self.reset()

    def reset(self) -> None:
        """The next accepted sample is t = 0 of a new episode."""
        self.start_ns: Optional[int] = None
        self.last_ns: Optional[int] = None

    def read(self, stamp_ns: int, names: Sequence[str], position: Sequence[float],
             velocity: Sequence[float]) -> tuple[float, list[float]]:
        """``(t, x)`` of one JointState, or :class:`Rejected` naming why not.

        Causes: ``no_stamp`` (stamp 0), ``time_backwards`` / ``time_repeated`` (not after the
        last accepted stamp), ``joint_missing`` (``joint.name`` not in ``name``),
        ``duplicate_joint`` (in it twice), ``length`` (``position`` / ``velocity`` neither
        empty nor one value per name), ``no_position``, ``no_velocity`` (n = 2),
        ``non_finite`` (the joint's position or velocity NaN or Inf; other joints' values are
        not used and not checked).
        """
        if stamp_ns <= 0:
            raise Rejected("no_stamp", "header stamp 0 (unset): the sample time is unknown")
        if self.last_ns is not None and stamp_ns <= self.last_ns:
            cause = "time_repeated" if stamp_ns == self.last_ns else "time_backwards"
            raise Rejected(cause, f"stamp {stamp_ns} ns after {self.last_ns} ns")
        names = list(names)
        joint = self.map.joint
        count = names.count(joint)
        if count == 0:
            raise Rejected("joint_missing", f"no joint {joint!r} in {names}")
        if count > 1:
            raise Rejected("duplicate_joint", f"joint {joint!r} {count} times in {names}")
        i = names.index(joint)
        pos = self._value(position, len(names), i, "position")
        vel = self._value(velocity, len(names), i, "velocity") if self.map.n == 2 else 0.0
        if not (math.isfinite(pos) and math.isfinite(vel)):
            raise Rejected("non_finite", f"{joint}: position {pos}, velocity {vel}")
        if self.start_ns is None:
            self.start_ns = stamp_ns
        self.last_ns = stamp_ns
        return (stamp_ns - self.start_ns) / 1e9, self.map.state(pos, vel)

    @staticmethod
    def _value(values: Sequence[float], count: int, i: int, what: str) -> float:
        if len(values) == 0:
            raise Rejected(f"no_{what}", f"the message has no {what}s")
        if len(values) != count:
            raise Rejected("length", f"{len(values)} {what}s for {count} names")
        return float(values[i])


def build_joint_map(p: Mapping[str, Any]) -> JointMap:
    """The :class:`JointMap` of a node's parameters (the bridge's builder)."""
    return JointMap(int(p["order"]), p["joints"], p["joint.name"], p["joint.inertia"],
                    p["controller_name"])


def check_plant_interface(p: Mapping[str, Any]) -> Optional[JointMap]:
    """The plant's joint map when ``interface: joint`` (None for ``state``).

    Raises
    ------
    ValueError
        When the joint mode's rules fail (n = 1 or 2, real time, the joint among the joints).
    """
    if p["interface"] != "joint":
        return None
    if p["lockstep"]:
        raise ValueError("interface: joint needs lockstep: false (a ros2_control robot runs "
                         "on its own clock; set lockstep: false in '/**')")
    return build_joint_map(p)


def check_robot_loop(plant: Mapping[str, Any], controller: Mapping[str, Any],
                     bridge: Mapping[str, Any]) -> JointMap:
    """The rules of plant (joint mode) <-> bridge <-> controller (the launch's ``robot:=true``).

    The bridge and the plant must name the same joints, joint, inertia and controller; the
    order is the same for all three; the controller feeds back ``state``.
    """
    jmap = build_joint_map(bridge)
    if plant["interface"] != "joint":
        raise ValueError("plant.interface: must be joint for the ros2_control loop, got "
                         f"{plant['interface']!r}")
    check_plant_interface(plant)
    for name in ("order", "lockstep", "joints", "joint.name", "joint.inertia",
                 "controller_name"):
        if plant[name] != bridge[name]:
            raise ValueError(f"{name}: must be the same for plant and {BRIDGE}, got "
                             f"{plant[name]!r} and {bridge[name]!r}")
    if controller["order"] != bridge["order"]:
        raise ValueError(f"order: must be the same for controller and {BRIDGE}")
    if controller["feedback"] != "state":
        raise ValueError("controller.feedback: must be state with the ros2_control bridge "
                         f"(it publishes state), got {controller['feedback']!r}")
    return jmap

"""Every joint of a ros2_control robot, the limits of its commands, the divergence guard.

:mod:`pt_core.joint` maps one joint to the canonical form.  A robot has several: with
``controlled_joints`` the bridge drives each listed joint as a chain of its own (its own
controller, target and tp, on the topics ``<joint>/state`` and ``<joint>/control``), and
gathers the chains' controls of one sample time into one command vector (:class:`Chains`).
Without it the bridge drives the one joint ``joint.name`` on ``state`` and ``control``, as
before.  The command of each joint is J u (``inertias`` / ``joint.inertia``), or, with a robot
model (``dynamics.model``), the computed torque tau = M(q) u + c(q, q') that the robot
package works out (each joint then is the double integrator, ``system.a = 0``).

:class:`CommandLimits` is what stands between that command and the robot: each value is
clamped to its joint's limit (``joint.effort_limit``, or the model's actuator range) and every
clamp is counted; the divergence guard stops the robot (every command 0, latched until a
reset) when a joint's requested command is ``divergence.command_ratio`` times beyond its
limit or has been clamped for longer than ``divergence.saturated_time``.

The robot's parameter files name one controller per joint (sections ``/<joint>/controller``,
a shared ``/**/controller``); :func:`load_robot_file` reads them per node name, in the order
rcl applies them.  Nothing here knows ROS or MuJoCo.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Mapping, Optional, Sequence

import yaml

from . import joint as _joint
from .joint import JointMap, Rejected
from .paramfile import flatten
from .params import ParamSpec

__all__ = ["CONTROLLED_JOINTS", "INERTIAS", "EFFORT_LIMIT", "DYNAMICS_MODEL",
           "SATURATED_TIME", "COMMAND_RATIO", "BRIDGE_PARAMS", "SIM", "SIM_PARAMS", "Chains",
           "CommandLimits", "build_bridge", "joint_vector", "load_robot_file",
           "check_mujoco_loop"]

#: The MuJoCo robot simulator's node name (package pt_mujoco_sim).
SIM = "mujoco_sim"

CONTROLLED_JOINTS = ParamSpec(
    "controlled_joints", "string_array", [],
    "The joints the bridge drives, each its own canonical chain with its own controller: "
    "state on <joint>/state, control from <joint>/control (a subset of joints, unique). "
    "Empty: the one joint joint.name, on state and control.", read_only=True)
INERTIAS = ParamSpec(
    "inertias", "double_array", [],
    "J of each joint of controlled_joints (command J u) when there is no dynamics.model; "
    "empty: joint.inertia for every joint.", read_only=True)
EFFORT_LIMIT = ParamSpec(
    "joint.effort_limit", "double_array", [],
    "Limit of |command| of each joint of joints (N m, or the velocity for n = 1): empty "
    "(none; with dynamics.model the model's actuator range), one value for every joint, or "
    "one per joint. With dynamics.model the tighter of the two. No command beyond it leaves "
    "the bridge; each clamp is counted (clamped.<joint>).")
DYNAMICS_MODEL = ParamSpec(
    "dynamics.model", "string", "",
    "A robot model (MJCF or URDF path, or a model shipped by pt_mujoco_sim): the command is "
    "the computed torque tau = M(q) u + c(q, q') of MuJoCo's inverse dynamics, every joint "
    "the double integrator (use system.a = 0); q, q' of every joint of the model from "
    "joint_states. Empty: tau = J u.", read_only=True)
SATURATED_TIME = ParamSpec(
    "divergence.saturated_time", "double", 0.5,
    "Divergence guard: a joint whose command was clamped at its limit for longer than this "
    "(s of sample time) stops the robot: every command 0, ERROR on /diagnostics naming the "
    "joint, until ~/reset (0 = off).", lo=0.0, hi=3600.0)
COMMAND_RATIO = ParamSpec(
    "divergence.command_ratio", "double", 100.0,
    "Divergence guard: a joint whose requested command is beyond this many times its limit "
    "stops the robot at once (as divergence.saturated_time; 0 = off).", lo=0.0, hi=1e12)

#: The bridge's parameters: the single joint's (pt_core.joint) and the robot's.
BRIDGE_PARAMS: tuple[ParamSpec, ...] = _joint.BRIDGE_PARAMS + (
    CONTROLLED_JOINTS, INERTIAS, EFFORT_LIMIT, DYNAMICS_MODEL, SATURATED_TIME, COMMAND_RATIO)

# -- the simulator's parameters (its logic is pt_mujoco_sim's) ----------------------------------
SIM_MODEL = ParamSpec(
    "model", "string", "two_link_arm",
    "The robot: a model shipped by pt_mujoco_sim (pendulum, two_link_arm, two_link_arm_urdf) "
    "or the path of an MJCF or URDF file.", read_only=True)
SIM_JOINTS = ParamSpec(
    "joints", "string_array", ["joint1", "joint2"],
    "The joints of {controller_name}/commands, in its order (its 'joints' parameter); "
    "joint_states reports every hinge and slide joint of the model.", read_only=True)
SIM_CONTROLLER = ParamSpec(
    "controller_name", "string", "effort_controller",
    "Name of the simulated forward command controller (its topic is "
    "{controller_name}/commands).", read_only=True)
Q0 = ParamSpec("q0", "double_array", [],
               "Initial position of every joint of joint_states (empty: the model's).")
QD0 = ParamSpec("qd0", "double_array", [],
                "Initial velocity of every joint of joint_states (empty: at rest).")
SUBSTEPS = ParamSpec("substeps", "int", 5,
                     "Physics steps per control period (the timestep is "
                     "1 / (rate_hz * substeps); the model's integrator).", read_only=True,
                     lo=1, hi=1000)
#: The simulator's own parameters (:mod:`pt_core.nodes` adds the loop settings it shares with
#: the plant: duration, autostart, lockstep_timeout, publish_clock).
SIM_PARAMS: tuple[ParamSpec, ...] = (SIM_MODEL, SIM_JOINTS, SIM_CONTROLLER, Q0, QD0, SUBSTEPS)


def _limits(values: Sequence[float], count: int, where: str) -> list[float]:
    values = [float(v) for v in values]
    if len(values) not in (0, 1, count):
        raise ValueError(f"{where}: must be empty, one value, or one per joint ({count}), "
                         f"got {len(values)}")
    if any(not v > 0.0 for v in values):
        raise ValueError(f"{where}: must be > 0, got {values}")
    return values * count if len(values) == 1 else (values or [math.inf] * count)


class Chains:
    """The controlled joints of a robot, each a :class:`pt_core.joint.JointMap`.

    Parameters
    ----------
    n : {1, 2}
        Order of every chain.
    joints : sequence of str
        The forward command controller's joints, in its order.
    controlled : sequence of str
        The driven joints (empty: ``[joint]`` on the topics ``state`` / ``control``).
    joint : str
        ``joint.name`` (used when ``controlled`` is empty).
    inertias : sequence of float
        J per controlled joint (empty: ``inertia`` for each).
    inertia : float
        ``joint.inertia``.
    controller_name : str, optional
    effort_limit : sequence of float
        ``joint.effort_limit`` (see :data:`EFFORT_LIMIT`).
    """

    def __init__(self, n: int, joints: Sequence[str], controlled: Sequence[str], joint: str,
                 inertias: Sequence[float] = (), inertia: float = 1.0,
                 controller_name: Optional[str] = None,
                 effort_limit: Sequence[float] = ()) -> None:
        controlled = list(controlled)
        self.single = not controlled
        names = [joint] if self.single else controlled
        if len(set(names)) != len(names):
            raise ValueError(f"controlled_joints: names must be unique, got {controlled}")
        inertias = [float(v) for v in inertias]
        if inertias and len(inertias) != len(names):
            raise ValueError(f"inertias: must have one value per joint of controlled_joints "
                             f"{names}, got {len(inertias)}")
        where = "controlled_joints" if not self.single else "joint.name"
        try:
            self.maps = [JointMap(n, joints, name, inertias[i] if inertias else inertia,
                                  controller_name) for i, name in enumerate(names)]
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
        self.n = n
        self.joints = list(joints)
        self.names = names
        self.limits = _limits(effort_limit, len(self.joints), "joint.effort_limit")

    @property
    def controller_name(self) -> str:
        return self.maps[0].controller_name

    @property
    def commands_topic(self) -> str:
        return self.maps[0].commands_topic

    @property
    def interface(self) -> str:
        return self.maps[0].interface

    def topic(self, chain: int, name: str) -> str:
        """``name`` (``state`` / ``control``) of a chain: ``<joint>/<name>``, or ``name`` for
        the single joint.
        """
        return name if self.single else f"{self.names[chain]}/{name}"

    def command(self, u: Sequence[float]) -> list[float]:
        """The command vector J u of every chain (0 for the joints not driven)."""
        data = [0.0] * len(self.joints)
        for m, ui in zip(self.maps, u):
            data[m.index] = m.command(ui)[m.index]
        return data

    def accelerations(self, u: Sequence[float], names: Sequence[str]) -> list[float]:
        """q'' over ``names`` (the model's joints) for computed torque: u of each chain, 0 for
        the others.
        """
        acc = dict(zip(self.names, u))
        return [float(acc.get(name, 0.0)) for name in names]


def joint_vector(names: Sequence[str], values: Sequence[float], wanted: Sequence[str],
                 what: str) -> list[float]:
    """``values`` of a JointState for the joints ``wanted``, in that order.

    Raises
    ------
    Rejected
        ``joint_missing``, ``length``, ``no_<what>`` or ``non_finite``.
    """
    names = list(names)
    if len(values) == 0:
        raise Rejected(f"no_{what}", f"the message has no {what}s")
    if len(values) != len(names):
        raise Rejected("length", f"{len(values)} {what}s for {len(names)} names")
    out = []
    for w in wanted:
        if names.count(w) != 1:
            raise Rejected("joint_missing", f"{what} of joint {w!r} not (once) in {names}")
        v = float(values[names.index(w)])
        if not math.isfinite(v):
            raise Rejected("non_finite", f"{w}: {what} {v}")
        out.append(v)
    return out


@dataclass
class CommandLimits:
    """The limit of each command, the counted clamps and the divergence guard.

    Parameters
    ----------
    joints : sequence of str
        The command's joints.
    limits : sequence of float
        |command| limit per joint (``inf``: none).
    saturated_time : float
        Guard: clamped continuously for longer than this (s of sample time) trips (0: off).
    command_ratio : float
        Guard: a request beyond this many times the limit trips at once (0: off).

    Attributes
    ----------
    clamped : dict
        Clamps so far per joint.
    tripped : str or None
        Why the guard stopped the robot (None: it did not).
    """

    joints: Sequence[str]
    limits: Sequence[float]
    saturated_time: float = 0.5
    command_ratio: float = 100.0
    clamped: dict = field(init=False)
    tripped: Optional[str] = field(init=False, default=None)

    def __post_init__(self) -> None:
        self.joints, self.limits = list(self.joints), [float(v) for v in self.limits]
        if len(self.joints) != len(self.limits):
            raise ValueError("joint.effort_limit: one limit per joint")
        self.clamped = {j: 0 for j in self.joints}
        self.reset()

    def reset(self) -> None:
        """A new episode: the guard released (the clamp counts stay)."""
        self.tripped = None
        self._since: list[Optional[float]] = [None] * len(self.joints)

    def zeros(self) -> list[float]:
        return [0.0] * len(self.joints)

    def apply(self, t: float, command: Sequence[float]) -> list[float]:
        """The command to send for sample time ``t``: each value clamped to its limit, or
        every value 0 once the guard has tripped (a non-finite request trips it too).
        """
        if self.tripped is not None:
            return self.zeros()
        out = []
        for i, (j, c, lim) in enumerate(zip(self.joints, command, self.limits)):
            c = float(c)
            if not math.isfinite(c):
                return self._trip(f"{j}: requested command {c} (not finite)")
            if self.command_ratio > 0.0 and abs(c) > self.command_ratio * lim:
                return self._trip(f"{j}: requested command {c:.6g} is beyond "
                                  f"{self.command_ratio:g} x its limit {lim:g} (diverging)")
            if abs(c) > lim:
                self.clamped[j] += 1
                if self._since[i] is None:
                    self._since[i] = t
                if 0.0 < self.saturated_time < t - self._since[i] - 1e-9:
                    return self._trip(f"{j}: command at its limit {lim:g} for "
                                      f"{t - self._since[i]:.6g} s > "
                                      f"divergence.saturated_time {self.saturated_time:g} s "
                                      "(saturated)")
                c = math.copysign(lim, c)
            else:
                self._since[i] = None
            out.append(c)
        return out

    def _trip(self, why: str) -> list[float]:
        self.tripped = why
        return self.zeros()


def build_bridge(p: Mapping[str, Any]) -> tuple[Chains, CommandLimits]:
    """The bridge's :class:`Chains` and :class:`CommandLimits` from its parameters (the model's
    actuator ranges are the robot package's to add, :class:`CommandLimits` is rebuilt then).
    """
    chains = Chains(int(p["order"]), p["joints"], p["controlled_joints"], p["joint.name"],
                    p["inertias"], p["joint.inertia"], p["controller_name"],
                    p["joint.effort_limit"])
    if p["dynamics.model"] and chains.n != 2:
        raise ValueError("dynamics.model: computed torque needs effort joints (order 2)")
    return chains, CommandLimits(chains.joints, chains.limits, p["divergence.saturated_time"],
                                 p["divergence.command_ratio"])


# -- parameter files with one controller per joint ---------------------------------------------
def _pattern(key: str) -> re.Pattern:
    """The node names a parameter file's key applies to (rcl: ``/**`` any namespaces,
    ``*`` one name).
    """
    key = key if key.startswith("/") else "/" + key
    out = ""
    for part in key.strip("/").split("/"):
        out += "(/[^/]+)*" if part == "**" else "/" + ("[^/]+" if part == "*" else re.escape(part))
    return re.compile(f"^{out}$")


def node_params(doc: Mapping, fqn: str) -> dict[str, Any]:
    """The parameters a node named ``fqn`` (``/joint1/controller``) gets from a parsed
    parameter file: every matching section, later ones overriding earlier ones (as rcl does).
    """
    out: dict[str, Any] = {}
    for key, body in doc.items():
        if not isinstance(body, Mapping) or not isinstance(body.get("ros__parameters"), Mapping):
            raise ValueError(f"parameter file: section {key!r} has no 'ros__parameters' map")
        if _pattern(str(key)).match(fqn):
            out.update(flatten(body["ros__parameters"]))
    return out


def load_robot_file(path: str, namespace: str = "") -> dict[str, Any]:
    """A robot's parameter file: ``{"bridge", "sim", "controllers": {joint: params}}``,
    each resolved and checked (:func:`check_mujoco_loop`).

    Raises
    ------
    ValueError
        Naming the file, the node and the rule.
    """
    from .nodes import resolve_params
    with open(path, encoding="utf-8") as fh:
        try:
            doc = yaml.safe_load(fh) or {}
        except yaml.YAMLError as exc:
            raise ValueError(f"parameter file {path}: invalid YAML: {exc}") from None
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    bridge = resolve_params(_joint.BRIDGE, node_params(doc, f"{ns}/{_joint.BRIDGE}"))
    sim = resolve_params(SIM, node_params(doc, f"{ns}/{SIM}"))
    chains, _ = build_bridge(bridge)
    names = chains.names if not chains.single else []
    controllers = {}
    for name in names or [""]:
        fqn = f"{ns}/{name}/controller" if name else f"{ns}/controller"
        try:
            controllers[name] = resolve_params("controller", node_params(doc, fqn))
        except ValueError as exc:
            raise ValueError(f"{fqn}: {exc}") from None
    out = {"bridge": bridge, "sim": sim, "controllers": controllers, "chains": chains}
    check_mujoco_loop(out)
    return out


def check_mujoco_loop(robot: Mapping[str, Any]) -> None:
    """The rules of simulator <-> bridge <-> controllers: the same joints, controller name,
    rate and clock; every controller of the bridge's order, feeding back ``state``, with
    ``system.a = 0`` under computed torque, and building (each joint's law and reference).
    """
    from .config import build_controller
    bridge, sim = robot["bridge"], robot["sim"]
    for name in ("joints", "controller_name", "rate_hz", "lockstep"):
        if sim[name] != bridge[name]:
            raise ValueError(f"{name}: must be the same for {SIM} and {_joint.BRIDGE}, got "
                             f"{sim[name]!r} and {bridge[name]!r}")
    for name, c in robot["controllers"].items():
        who = f"{name}/controller" if name else "controller"
        for key in ("order", "rate_hz", "lockstep"):
            if c[key] != bridge[key]:
                raise ValueError(f"{key}: must be the same for {who} and {_joint.BRIDGE}, "
                                 f"got {c[key]!r} and {bridge[key]!r}")
        if c["feedback"] != "state":
            raise ValueError(f"{who}.feedback: must be state with the ros2_control bridge")
        if bridge["dynamics.model"] and any(a != 0.0 for a in c["system.a"]):
            raise ValueError(f"{who}.system.a: must be zeros with the computed torque of "
                             f"dynamics.model (each joint is q'' = u), got {c['system.a']}")
        try:
            build_controller(c)
        except ValueError as exc:
            raise ValueError(f"{who}: {exc}") from None

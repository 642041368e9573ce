"""The lockstep robot loop without ROS: what simulator, bridge and controllers compute.

:func:`run_lockstep` runs one episode of a robot parameter file
(:func:`pt_core.robot.load_robot_file`) with the very calls the nodes make at each sample:
the simulator's :class:`~pt_mujoco_sim.robot.Robot` (state of sample k, command held over
one period), the bridge's sample time from the stamps, its command (J u, or the computed
torque of :class:`~pt_mujoco_sim.dynamics.InverseDynamics`) through
:class:`pt_core.robot.CommandLimits`, and each joint's law
(:func:`pt_core.config.build_controller`).  A lockstep run of the nodes over DDS equals it
sample for sample; the figures of docs/robots.md come from it and from those runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Optional

import numpy as np

from pt_core.config import build_controller
from pt_core.nodes import resolve_params
from pt_core.reference import continue_controller
from pt_core.robot import build_bridge

from .dynamics import InverseDynamics, bridge_limits
from .robot import Robot

__all__ = ["Episode", "run_lockstep", "stamp_offset_ns"]


def stamp_offset_ns(k: int, rate_hz: float) -> int:
    """Sample k's stamp after sample 0's (ns): the simulator stamps start + this, and the
    bridge's sample time is this / 1e9.
    """
    return round(k * 1e9 / rate_hz)


@dataclass
class Episode:
    """One lockstep episode, sample by sample.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times (N,).
    names : list of str
        Every joint of the robot (the columns of ``q`` and ``qd``).
    q, qd : numpy.ndarray
        (N, joints): positions and velocities at each sample.
    chains : list of str
        The controlled joints (the columns of ``u`` and ``r``).
    u : numpy.ndarray
        (N, chains): each joint's law output.
    r : numpy.ndarray
        (N, chains): each joint's reference position (its setpoint), NaN without one.
    command : numpy.ndarray
        (N, commanded joints): the command the bridge sent (after its limits).
    tripped : str or None
        Why the guard stopped the robot, if it did.
    clamped : dict
        The bridge's clamps per commanded joint.
    """

    t: np.ndarray
    names: list
    q: np.ndarray
    qd: np.ndarray
    chains: list
    u: np.ndarray
    r: np.ndarray
    command: np.ndarray
    tripped: Optional[str]
    clamped: dict

    def error_at(self, tp: float) -> dict[str, float]:
        """|q - r| of each controlled joint at the first sample at or after ``tp``."""
        k = int(np.searchsorted(self.t, tp - 1e-12))
        return {name: float(abs(self.q[k, self.names.index(name)] - self.r[k, i]))
                for i, name in enumerate(self.chains)}


def run_lockstep(robot: Mapping[str, Any], steps: Optional[int] = None,
                 changes: Optional[Mapping[int, Mapping[str, Mapping[str, Any]]]] = None
                 ) -> Episode:
    """One lockstep episode of a loaded robot file (``load_robot_file``'s dict).

    ``steps``: samples after the first (default: the simulator's ``duration``).
    ``changes``: ``{k: {joint: {name: value}}}``, parameter changes of a joint's controller
    that act from sample k on (a parameter set answered before the controller computes
    sample k, as ``ros2 param set`` on ``/<joint>/controller``).
    """
    sim, bridge = robot["sim"], robot["bridge"]
    rate = sim["rate_hz"]
    dyn = InverseDynamics(bridge["dynamics.model"], bridge["joints"]) \
        if bridge["dynamics.model"] else None
    chains, _ = build_bridge(bridge)
    limits = bridge_limits(bridge, dyn)
    params = [dict(robot["controllers"][name if not chains.single else ""])
              for name in chains.names]
    laws = [build_controller(p) for p in params]
    changes = dict(changes or {})
    arm = Robot(sim["model"], sim["joints"], rate, sim["substeps"])
    arm.reset(sim["q0"], sim["qd0"])
    steps = int(round(sim["duration"] * rate)) if steps is None else steps
    cols = {"t": [], "q": [], "qd": [], "u": [], "r": [], "command": []}
    for k in range(steps + 1):
        t = stamp_offset_ns(k, rate) / 1e9
        for joint, values in changes.get(k, {}).items():
            i = chains.names.index(joint)
            new = resolve_params("controller", {**params[i], **values})
            laws[i] = continue_controller(laws[i], build_controller(new), params[i], new)
            params[i] = new
        q, qd = arm.positions(), arm.velocities()
        u, r = [], []
        for law, name in zip(laws, chains.names):
            i = arm.names.index(name)
            out = law.compute(t, [q[i], qd[i]])
            u.append(out.u if math.isfinite(out.u) else 0.0)
            last = getattr(law, "last_r", None)
            r.append(float(last[0]) if last is not None else math.nan)
        if dyn is not None:
            tau = dyn.torque(q, qd, chains.accelerations(u, dyn.names)).tolist()
        else:
            tau = chains.command(u)
        cmd = limits.apply(t, tau)
        for key, val in (("t", t), ("q", q), ("qd", qd), ("u", u), ("r", r), ("command", cmd)):
            cols[key].append(val)
        if k < steps:
            arm.apply(cmd)
            arm.step()
    return Episode(np.array(cols["t"]), arm.names, np.array(cols["q"]), np.array(cols["qd"]),
                   chains.names, np.array(cols["u"]), np.array(cols["r"]),
                   np.array(cols["command"]), limits.tripped, dict(limits.clamped))

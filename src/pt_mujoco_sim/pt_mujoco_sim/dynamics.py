"""Computed torque from a robot model: tau = M(q) u + c(q, q'), MuJoCo's inverse dynamics.

With every joint's acceleration set to the law's u, ``mj_inverse`` gives the joint forces
that produce exactly that acceleration at (q, q'): M(q) u plus the bias c (Coriolis,
centrifugal, gravity) minus the passive forces (joint damping, springs).  Sent as the
command, it makes each joint the double integrator q'' = u that the law assumes
(``system.a = 0``).  :class:`InverseDynamics` holds the model and maps the robot's joint
names onto it.  Nothing here knows ROS.
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence

import mujoco
import numpy as np

from pt_core.robot import CommandLimits, build_bridge

from .robot import Robot

__all__ = ["InverseDynamics", "bridge_limits"]


class InverseDynamics:
    """M(q), c(q, q') and tau = M(q) u + c(q, q') of a model's joints.

    Parameters
    ----------
    model : str
        A shipped model's name or an MJCF / URDF path (:func:`pt_mujoco_sim.robot.model_path`).
    joints : sequence of str
        The commanded joints, in the command's order (driven by motors: effort).

    Attributes
    ----------
    names : list of str
        Every hinge and slide joint of the model: the q and q' that :meth:`torque` takes.
    limits : numpy.ndarray
        ``(len(joints), 2)``: the actuators' effort ranges.
    """

    def __init__(self, model: str, joints: Sequence[str]) -> None:
        robot = Robot(model, joints, rate_hz=1.0)
        if robot.interface != "effort":
            raise ValueError(f"dynamics.model: computed torque needs effort actuators, the "
                             f"model's joints {list(joints)} are {robot.interface}-controlled")
        self.model, self.data = robot.model, robot.data
        self.names, self.joints, self.limits = robot.names, list(joints), robot.limits
        self._qadr, self._dadr = robot._qadr, robot._dadr
        self._cmd = self._dadr[[robot.names.index(j) for j in joints]]
        if self.model.nv != len(self.names):
            raise ValueError("dynamics.model: only hinge and slide joints are supported "
                             f"(the model has {self.model.nv} degrees of freedom, "
                             f"{len(self.names)} such joints)")

    def _set(self, q: Sequence[float], qd: Sequence[float]) -> None:
        d = self.data
        d.qpos[self._qadr] = q
        d.qvel[self._dadr] = qd

    def mass_matrix(self, q: Sequence[float]) -> np.ndarray:
        """M(q) over :attr:`names` (``mj_fullM``)."""
        self._set(q, np.zeros(len(self.names)))
        mujoco.mj_forward(self.model, self.data)
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, full)
        return full[np.ix_(self._dadr, self._dadr)]

    def torque(self, q: Sequence[float], qd: Sequence[float],
               qdd: Sequence[float]) -> np.ndarray:
        """The joint forces that give acceleration ``qdd`` at (q, q'), for :attr:`joints`.

        ``q``, ``qd``, ``qdd`` are over :attr:`names`; forces on joints that are not commanded
        are not returned (they are the robot's to hold).
        """
        self._set(q, qd)
        self.data.qacc[self._dadr] = qdd
        mujoco.mj_inverse(self.model, self.data)
        return self.data.qfrc_inverse[self._cmd].copy()


def bridge_limits(bridge: Mapping[str, Any],
                  dynamics: Optional[InverseDynamics] = None) -> CommandLimits:
    """The bridge's :class:`CommandLimits`: ``joint.effort_limit``, and with a model
    (``dynamics``) the tighter of it and the model's actuator range.
    """
    chains, limits = build_bridge(bridge)
    if dynamics is None:
        return limits
    model = np.max(np.abs(dynamics.limits), axis=1)
    tight = np.minimum(np.asarray(chains.limits, dtype=float), model).tolist()
    return CommandLimits(chains.joints, tight, limits.saturated_time, limits.command_ratio)

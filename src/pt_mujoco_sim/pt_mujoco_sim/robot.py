"""A MuJoCo model as a ros2_control robot: its joints, its actuators, one control period.

:class:`Robot` loads an MJCF or URDF file (:func:`model_path`: a shipped model's name or a
path), finds every hinge and slide joint (what ``joint_state_broadcaster`` reports) and, for
the joints a forward command controller commands (``joints``, in its order), the actuator
that drives each: a ``motor`` (the command is an effort) or a ``velocity`` servo (the command
is a velocity).  A URDF has no actuators: each commanded joint then gets a motor whose range
is the joint's effort limit (MuJoCo reads ``<limit effort>`` as the joint's actuator force
range).  :meth:`Robot.apply` clamps each command to its actuator's ``ctrlrange`` (as hardware
limits it) and counts every clamp; :meth:`Robot.step` advances one control period of
``substeps`` physics steps with the command held.  Nothing here knows ROS.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional, Sequence

import mujoco
import numpy as np

__all__ = ["SHIPPED", "models_dir", "model_path", "load_spec", "Robot"]

#: The models this package ships (``model: <name>``), file names in :func:`models_dir`.
SHIPPED = {"pendulum": "pendulum.xml", "two_link_arm": "two_link_arm.xml",
           "two_link_arm_urdf": "two_link_arm.urdf"}
_JOINT_TYPES = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


def models_dir() -> Path:
    """``share/pt_mujoco_sim/models`` of the installed package (the source tree's otherwise)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        path = Path(get_package_share_directory("pt_mujoco_sim")) / "models"
        if path.is_dir():
            return path
    except (ImportError, LookupError, ValueError, OSError):   # not installed, no AMENT_PREFIX_PATH
        pass
    return Path(__file__).resolve().parents[1] / "models"


def model_path(model: str) -> Path:
    """The file of ``model``: a name of :data:`SHIPPED` or a path to an MJCF / URDF file.

    Raises
    ------
    ValueError
        Naming the model and the shipped names when there is no such file.
    """
    if model in SHIPPED:
        return models_dir() / SHIPPED[model]
    path = Path(model).expanduser()
    if not path.is_file():
        raise ValueError(f"model: no file {model!r} and not a shipped model "
                         f"({', '.join(SHIPPED)})")
    return path.resolve()


def load_spec(model: str, joints: Sequence[str] = ()) -> mujoco.MjSpec:
    """The model's ``MjSpec``, with a motor added for each joint of ``joints`` that no
    actuator drives (a URDF's joints), its range the joint's effort limit.

    Raises
    ------
    ValueError
        The file does not load, or names a joint it does not have.
    """
    path = model_path(model)
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception as exc:  # noqa: BLE001 - MuJoCo raises ValueError or its own errors
        raise ValueError(f"model: {path} does not load: {exc}") from None
    driven = {a.target for a in spec.actuators if a.trntype == mujoco.mjtTrn.mjTRN_JOINT}
    names = {j.name for j in spec.joints}
    for name in joints:
        if name not in names:
            raise ValueError(f"joints: the model {path.name} has no joint {name!r} "
                             f"(it has {sorted(names)})")
        if name in driven:
            continue
        joint = spec.joint(name)
        act = spec.add_actuator()
        act.name = name
        act.target = name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_motor()
        lo, hi = joint.actfrcrange
        if joint.actfrclimited != mujoco.mjtLimited.mjLIMITED_FALSE and lo < hi:
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrlrange = list(joint.actfrcrange)
    return spec


def _interface(m: mujoco.MjModel, a: int) -> Optional[str]:
    """``effort`` (a motor), ``velocity`` (a velocity servo) or None for actuator ``a``."""
    fixed = m.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
    none = m.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE
    bias, gain = m.actuator_biasprm[a], m.actuator_gainprm[a, 0]
    if not (fixed and none):
        return None
    if m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE:
        return "effort"
    if (m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE and bias[0] == 0.0
            and bias[1] == 0.0 and bias[2] == -gain):
        return "velocity"
    return None


class Robot:
    """One MuJoCo robot: state of every joint, the commanded joints' actuators.

    Parameters
    ----------
    model : str
        A shipped model's name (:data:`SHIPPED`) or the path of an MJCF or URDF file.
    joints : sequence of str
        The commanded joints, in the forward command controller's order (each driven by one
        actuator with a joint transmission, all of one interface).
    rate_hz : float
        Control rate: one :meth:`step` is ``1 / rate_hz`` s.
    substeps : int
        Physics steps per control period (the model's timestep becomes
        ``1 / (rate_hz * substeps)``; its integrator is kept).

    Attributes
    ----------
    names : list of str
        Every hinge and slide joint, in the model's order (what ``joint_states`` lists).
    interface : {"effort", "velocity"}
        The commanded joints' command interface.
    limits : numpy.ndarray
        ``(len(joints), 2)``: each command's range (``-inf, inf`` for an unlimited actuator).
    clamped : list of int
        Commands clamped to their range so far, per commanded joint.
    """

    def __init__(self, model: str, joints: Sequence[str], rate_hz: float,
                 substeps: int = 1) -> None:
        joints = list(joints)
        if not joints or len(set(joints)) != len(joints):
            raise ValueError(f"joints: must be a non-empty list of unique names, got {joints}")
        if not (substeps >= 1 and rate_hz > 0):
            raise ValueError(f"substeps: must be >= 1 (got {substeps}), rate_hz > 0")
        self.path = model_path(model)
        self.model = load_spec(model, joints).compile()
        m = self.model
        m.opt.timestep = 1.0 / (rate_hz * substeps)
        self.substeps = int(substeps)
        self.data = mujoco.MjData(m)
        ids = [j for j in range(m.njnt) if int(m.jnt_type[j]) in _JOINT_TYPES]
        self.names = [m.joint(j).name for j in ids]
        self._qadr = np.array([m.jnt_qposadr[j] for j in ids], dtype=int)
        self._dadr = np.array([m.jnt_dofadr[j] for j in ids], dtype=int)
        self.joints = joints
        acts, kinds = [], set()
        for name in joints:
            if name not in self.names:
                raise ValueError(f"joints: {name!r} is not a hinge or slide joint of "
                                 f"{self.path.name} ({self.names})")
            jid = m.joint(name).id
            found = [a for a in range(m.nu) if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
                     and m.actuator_trnid[a, 0] == jid]
            if len(found) != 1:
                raise ValueError(f"joints: {name!r} must be driven by exactly one actuator, "
                                 f"{len(found)} drive it")
            kind = _interface(m, found[0])
            if kind is None:
                raise ValueError(f"joints: the actuator of {name!r} is neither a motor nor a "
                                 "velocity servo")
            acts.append(found[0])
            kinds.add(kind)
        if len(kinds) != 1:
            raise ValueError(f"joints: every commanded joint needs one interface, got {kinds}")
        self.interface = kinds.pop()
        self._acts = np.array(acts, dtype=int)
        lim = np.tile([-math.inf, math.inf], (len(joints), 1))
        for i, a in enumerate(acts):
            if m.actuator_ctrllimited[a]:
                lim[i] = m.actuator_ctrlrange[a]
        self.limits = lim
        self.reset()

    # -- state ---------------------------------------------------------------------------------
    def reset(self, q0: Sequence[float] = (), qd0: Sequence[float] = ()) -> None:
        """Start from ``q0`` / ``qd0`` (one per joint of :attr:`names`; empty: the model's
        reference configuration, at rest), time 0, every command 0, the clamp counts 0.
        """
        mujoco.mj_resetData(self.model, self.data)
        for what, values, adr in (("q0", q0, self._qadr), ("qd0", qd0, self._dadr)):
            values = list(values)
            if not values:
                continue
            if len(values) != len(self.names):
                raise ValueError(f"{what}: must have one value per joint {self.names}, got "
                                 f"{len(values)}")
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"{what}: must be finite, got {values}")
            (self.data.qpos if what == "q0" else self.data.qvel)[adr] = values
        mujoco.mj_forward(self.model, self.data)
        self.clamped = [0] * len(self.joints)
        self.steps = 0

    @property
    def time(self) -> float:
        """Simulated time (s) since :meth:`reset`."""
        return self.data.time

    def positions(self) -> list[float]:
        """q of every joint of :attr:`names`."""
        return self.data.qpos[self._qadr].tolist()

    def velocities(self) -> list[float]:
        """q' of every joint of :attr:`names`."""
        return self.data.qvel[self._dadr].tolist()

    def efforts(self) -> list[float]:
        """The actuator force on every joint of :attr:`names` in the last physics step."""
        return self.data.qfrc_actuator[self._dadr].tolist()

    # -- commands ------------------------------------------------------------------------------
    def apply(self, command: Sequence[float]) -> list[bool]:
        """Hold ``command`` (one finite value per commanded joint) from now on, each clamped
        to its actuator's range; returns which values were clamped (counted in
        :attr:`clamped`).

        Raises
        ------
        ValueError
            Wrong length or a non-finite value (nothing is applied).
        """
        c = np.asarray(command, dtype=float)
        if c.shape != (len(self.joints),):
            raise ValueError(f"command: {c.size} values for the {len(self.joints)} joints "
                             f"{self.joints}")
        if not np.all(np.isfinite(c)):
            raise ValueError(f"command: NaN or Inf in {c.tolist()}")
        held = np.clip(c, self.limits[:, 0], self.limits[:, 1])
        hit = (held != c).tolist()
        for i, h in enumerate(hit):
            self.clamped[i] += h
        self.data.ctrl[self._acts] = held
        return hit

    def command(self) -> list[float]:
        """The command held now (after clamping)."""
        return self.data.ctrl[self._acts].tolist()

    def step(self) -> None:
        """Advance one control period: :attr:`substeps` physics steps, the command held."""
        for _ in range(self.substeps):
            mujoco.mj_step(self.model, self.data)
        self.steps += 1

    def finite(self) -> bool:
        """Whether every position and velocity is finite (MuJoCo resets a diverged state)."""
        return bool(np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel)))

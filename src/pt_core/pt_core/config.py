"""Build pt_core objects from node parameters (the same dicts the ROS nodes hold).

Each ``build_*`` takes the complete parameter dict of one node (see
:func:`pt_core.nodes.resolve_params`) and returns the object, raising
``ValueError`` naming the parameter and the rule on bad values.  The nodes
call these to validate a parameter change, and ``pt-sim`` calls them to run
the same configuration offline.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from . import registry
from .joint import check_plant_interface
from .control import Controller
from .nodes import NODES, resolve_params
from .paramfile import load_params_file
from .params import SYSTEM_A, SYSTEM_C
from .plant import X0, CanonicalPlant, Disturbance, MeasurementNoise
from .reference import with_reference

__all__ = ["build_plant", "build_observer", "build_controller", "ClosedLoopConfig"]


def _order(p: Mapping[str, Any]) -> int:
    return int(p["order"])


def build_plant(p: Mapping[str, Any]) -> tuple[CanonicalPlant, np.ndarray]:
    """The plant and its initial state from the ``plant`` node's parameters."""
    n = _order(p)
    a = SYSTEM_A.check(p["system.a"], n)
    c = SYSTEM_C.check(p["system.c"], n)
    x0 = np.array(X0.check(p["x0"], n))
    seed = int(p["disturbance.seed"])
    dist = Disturbance(p["disturbance.type"], p["disturbance.amplitudes"],
                       p["disturbance.frequencies"],
                       None if seed > 0 else p["disturbance.phases"], seed, n=n)
    noise = MeasurementNoise(p["noise.type"], p["noise.amplitude"], p["noise.frequency"],
                             p["noise.phase"], p["noise.std"], p["noise.seed"])
    check_plant_interface(p)   # interface: joint (the ros2_control joint mode) and its rules
    return CanonicalPlant(a, c, dist, noise, p["substeps"]), x0


def build_observer(p: Mapping[str, Any]):
    """The prescribed-time observer (Lemma 2) from the ``observer`` node's parameters."""
    from .observer import PrescribedTimeObserver
    n = _order(p)
    return PrescribedTimeObserver(
        a=SYSTEM_A.check(p["system.a"], n), c=SYSTEM_C.check(p["system.c"], n),
        T=p["T"], m0=p["m0"], r=p["r"], xhat0=p["xhat0"], after_T=p["after_T"],
        freeze_before=p["guard.freeze_before"], switch_before=p["guard.switch_before"],
        output_hold=p["output_hold"], substeps=p["substeps"])


def build_controller(p: Mapping[str, Any]) -> Controller:
    """The control law selected by ``law`` (:mod:`pt_core.registry`) from the
    ``controller`` node's parameters, on the error of its reference when ``reference.*``
    ask for one (:func:`pt_core.reference.with_reference`).
    """
    return with_reference(registry.law(p["law"]).make(p), p)


@dataclass
class ClosedLoopConfig:
    """The complete parameters of one closed-loop example (plant, observer, controller).

    Attributes
    ----------
    plant, observer, controller : dict
        Resolved parameter dicts of the three nodes.
    """

    plant: dict
    observer: dict
    controller: dict

    @classmethod
    def from_sections(cls, sections: Mapping[str, Mapping[str, Any]]) -> "ClosedLoopConfig":
        """Resolve and cross-check the three nodes' parameters."""
        cfg = cls(*(resolve_params(node, sections.get(node, {})) for node in NODES))
        cfg.check()
        return cfg

    @classmethod
    def from_file(cls, path: str) -> "ClosedLoopConfig":
        """Read a ROS 2 parameter file (:mod:`pt_core.paramfile`)."""
        return cls.from_sections(load_params_file(path))

    @property
    def uses_observer(self) -> bool:
        """True when the controller feeds back the observer's estimate (Theorem 2)."""
        return self.controller["feedback"] == "state_estimate"

    @property
    def tp(self) -> float | None:
        """The prescribed time, or None for a law without one (asymptotic laws)."""
        c = self.controller
        return c["tp"] if registry.law(c["law"]).has_tp(c) else None

    @property
    def T(self) -> float | None:
        """The observer's prescribed time, or None without an observer."""
        return self.observer["T"] if self.uses_observer else None

    def check(self) -> None:
        """Rules that involve two nodes (common parameters agree; T <= tp)."""
        for name in ("order", "system.a", "system.c", "rate_hz", "lockstep"):
            vals = {node: getattr(self, node)[name] for node in ("plant", "observer", "controller")}
            if len({repr(v) for v in vals.values()}) != 1:
                raise ValueError(f"{name}: must be the same for plant, observer and controller,"
                                 f" got {vals} (put it in the '/**' section)")
        if self.uses_observer and self.tp is not None:
            if self.observer["T"] > self.tp:
                raise ValueError(f"observer.T: must be <= controller.tp for output feedback "
                                 f"(Theorem 2), got T = {self.observer['T']} > tp = "
                                 f"{self.controller['tp']}")
        build_plant(self.plant)
        build_controller(self.controller)
        if self.uses_observer:
            build_observer(self.observer)

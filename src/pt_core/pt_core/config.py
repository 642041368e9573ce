"""Build pt_core objects from node parameters (the same dicts the ROS nodes hold).

Each ``build_*`` takes the complete parameter dict of one node (see
:func:`pt_core.params.resolve_params`) and returns the object, raising
``ValueError`` naming the parameter and the rule on bad values.  The nodes
call these in their on-set-parameters callbacks to validate a change, and
``pt-sim`` calls them to run the same configuration offline.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .baselines import LinearStateFeedback, Song2017, ntv_linear_limit_gains
from .control import Controller
from .ntv import NTVStateFeedback
from .params import load_params_file, resolve_params
from .plant import CanonicalPlant, Disturbance, MeasurementNoise
from .smc import PTSlidingMode
from .validation import require_vector

__all__ = ["build_plant", "build_observer", "build_controller", "ClosedLoopConfig"]


def _order(p: Mapping[str, Any]) -> int:
    return int(p["order"])


def build_plant(p: Mapping[str, Any]) -> tuple[CanonicalPlant, np.ndarray]:
    """The plant and its initial state from the ``plant`` node's parameters."""
    n = _order(p)
    a = require_vector("system.a", p["system.a"], length=n)
    c = require_vector("system.c", p["system.c"], length=n)
    x0 = require_vector("x0", p["x0"], length=n)
    seed = int(p["disturbance.seed"])
    dist = Disturbance(p["disturbance.type"], p["disturbance.amplitudes"],
                       p["disturbance.frequencies"],
                       None if seed > 0 else p["disturbance.phases"], seed, n=n)
    noise = MeasurementNoise(p["noise.type"], p["noise.amplitude"], p["noise.frequency"],
                             p["noise.phase"], p["noise.std"], p["noise.seed"])
    return CanonicalPlant(a, c, dist, noise, p["substeps"]), x0


def build_observer(p: Mapping[str, Any]):
    """The prescribed-time observer (Lemma 2) from the ``observer`` node's parameters."""
    from .observer import PrescribedTimeObserver
    n = _order(p)
    return PrescribedTimeObserver(
        a=require_vector("system.a", p["system.a"], length=n),
        c=require_vector("system.c", p["system.c"], length=n),
        T=p["T"], m0=p["m0"], r=require_vector("r", p["r"], length=n),
        xhat0=require_vector("xhat0", p["xhat0"], length=n), after_T=p["after_T"],
        freeze_before=p["guard.freeze_before"], switch_before=p["guard.switch_before"],
        output_hold=p["output_hold"], substeps=p["substeps"])


def build_controller(p: Mapping[str, Any]) -> Controller:
    """The control law selected by ``law`` from the ``controller`` node's parameters."""
    n = _order(p)
    a = require_vector("system.a", p["system.a"], length=n)
    law = p["law"]
    guard = dict(switch_before=p["guard.switch_before"], freeze_before=p["guard.freeze_before"])
    if law == "ntv":
        return NTVStateFeedback(n, a, p["ntv.k"], p["ntv.h_a"], p["ntv.h_b"], r=p["ntv.r"],
                                tp=p["tp"], k_post=p["ntv.k_post"], u_max=p["u_max"],
                                allow_low_gain=p["ntv.allow_low_gain"], **guard)
    if law == "smc":
        return PTSlidingMode(n, p["tp"], p["smc.k"], p["smc.h_a"], p["smc.h_b"], p["smc.dbar"],
                             p["smc.l"], boundary_layer=p["smc.boundary_layer"],
                             u_max=p["u_max"], allow_low_gain=p["smc.allow_low_gain"], **guard)
    if law == "linear":
        gains = p["linear.gains"]
        if list(gains) == [0.0]:
            gains = ntv_linear_limit_gains(n, p["linear.k"])
        require_vector("linear.gains", gains, length=n)
        return LinearStateFeedback(gains, u_max=p["u_max"])
    if law == "song2017":
        return Song2017(n, p["tp"], p["song2017.k"], p["song2017.gains"],
                        reading=p["song2017.reading"], u_max=p["u_max"], **guard)
    raise ValueError(f"law: must be one of ['ntv', 'smc', 'linear', 'song2017'], got {law!r}")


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
        cfg = cls(*(resolve_params(node, sections.get(node, {}))
                    for node in ("plant", "observer", "controller")))
        cfg.check()
        return cfg

    @classmethod
    def from_file(cls, path: str) -> "ClosedLoopConfig":
        """Read a ROS parameter file (``ros__parameters`` form)."""
        return cls.from_sections(load_params_file(path))

    @property
    def uses_observer(self) -> bool:
        """True when the controller feeds back the observer's estimate (Theorem 2)."""
        return self.controller["feedback"] == "state_estimate"

    def check(self) -> None:
        """Rules that involve two nodes (common parameters agree; T <= tp)."""
        for name in ("order", "system.a", "system.c", "rate_hz", "lockstep"):
            vals = {node: getattr(self, node)[name] for node in ("plant", "observer", "controller")}
            if len({repr(v) for v in vals.values()}) != 1:
                raise ValueError(f"{name}: must be the same for plant, observer and controller,"
                                 f" got {vals} (put it in the '/**' section)")
        if self.uses_observer and self.controller["law"] == "ntv" and self.controller["ntv.r"] == 1:
            if self.observer["T"] > self.controller["tp"]:
                raise ValueError(f"observer.T: must be <= controller.tp for output feedback "
                                 f"(Theorem 2), got T = {self.observer['T']} > tp = "
                                 f"{self.controller['tp']}")
        build_plant(self.plant)
        build_controller(self.controller)
        if self.uses_observer:
            build_observer(self.observer)

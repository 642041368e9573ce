"""A throw-away control law, u = -c x1 with demo_p.c > 0: the module a newcomer writes by
docs/architecture.md's "Adding a control law".

Not part of pt_core: ``test_adding_a_law.py`` registers it in a temporary registry (the
one line a new law adds to ``pt_core/registry.py``) and checks that the parameter file
reader, the controller's parameters, ``pt-sim`` and the law tests take it up unchanged.
"""

from __future__ import annotations

import random
from typing import Any, Mapping, Sequence

import numpy as np

from pt_core.control import Law, LawSpec, log_uniform
from pt_core.params import ORDER, ParamSpec
from pt_core.schedule import PHASE_ASYMPTOTIC

C = ParamSpec("demo_p.c", "double", 1.0, "Gain c of u = -c x1.", lo=0.0, lo_open=True,
              hi=1e6)
#: The law's parameters, as the controller declares them with ``law: demo_p``.
PARAMS = (C,)


class DemoP(Law):
    """u = -c x1 (asymptotic: no tp, no reference).

    Parameters
    ----------
    n : int
        System order.
    c : float
        Gain, > 0.
    u_max : float
        Actuator limit; 0 means none.
    """

    def __init__(self, n: int, c: float, u_max: float = 0.0) -> None:
        self.n = ORDER.check(n)
        self.c = C.check(c)
        super().__init__(u_max)

    def raw(self, t: float, x: Sequence[float]):
        return PHASE_ASYMPTOTIC, 0.0, -self.c * x[0]

    def raw_batch(self, t: float, x: np.ndarray) -> np.ndarray:
        return -self.c * x[0]


def _build(p: Mapping[str, Any]) -> DemoP:
    return DemoP(p["order"], p["demo_p.c"], u_max=p["u_max"])


def _example(n: int, rnd: random.Random) -> dict:
    return {"demo_p.c": log_uniform(rnd, 1e-3, 1e6)}


LAW = LawSpec("demo_p", "u = -c x1, the throw-away law of the recipe test", PARAMS, _build,
              example=_example)

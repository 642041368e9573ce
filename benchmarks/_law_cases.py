"""What the law benchmark (``bench_laws.py``) times: the point, the orders, and the laws
and observer of each order n (its targets: ``targets.py``).
"""

from __future__ import annotations

import math
import os
from typing import Tuple

from pt_core.ntv import NTVStateFeedback
from pt_core.smc import PTSlidingMode

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLE1 = os.path.join(REPO, "src", "pt_bringup", "config", "example1_ntv.yaml")

#: Orders of the headline table.
TABLE_ORDERS = (2, 3, 5, 8, 10)
#: Orders timed (the growth fit uses 3..10).
ALL_ORDERS = tuple(range(2, 11))
GROWTH_ORDERS = tuple(range(3, 11))

#: The benchmark point: before tp (phase "prescribed_time"), mu = 0.2.
T_EVAL = 1.0
TP = 6.0
H_A = 1.5  # a != b: the general h, not tanh
H_B = 1.0
FREEZE_BEFORE = 0.01

#: The sympy reference and pt_core must agree to this (relative) before timing.
AGREE_RTOL = 1e-9


def bench_state(n: int) -> Tuple[float, ...]:
    """The benchmark state for order n: moderate, alternating signs."""
    return tuple(0.3 * (-1.0) ** i / (i + 1) for i in range(n))


def gain(n: int) -> float:
    """Gain k = 2n (> n as Theorems 1 and 3 require; k = 6 for n = 3 as in Example 1)."""
    return 2.0 * n


def make_ntv(n: int) -> NTVStateFeedback:
    """The NTV law of order n (r = 1, tp = 6 s, a = 0)."""
    return NTVStateFeedback(n, [0.0] * n, gain(n), H_A, H_B, r=1, tp=TP, k_post=1.0,
                            freeze_before=FREEZE_BEFORE)


def make_smc(n: int) -> PTSlidingMode:
    """The sliding-mode law of order n (tp = 6 s, dbar = 0.03 (1 + sum |x_i|))."""
    return PTSlidingMode(n, TP, gain(n), H_A, H_B, [0.03] * (n + 1),
                         freeze_before=FREEZE_BEFORE)


def make_observer(n: int):
    """A prescribed-time observer of order n, or None when the module is unavailable.

    Returns
    -------
    (object or None, str)
        The observer and ``""``, or None and the reason it was skipped.
    """
    try:
        from pt_core.observer import PrescribedTimeObserver
    except Exception as exc:  # noqa: BLE001 - any failure means "skip"
        return None, f"observer unavailable ({type(exc).__name__}: {exc})"
    try:
        r = [float(math.comb(n, i)) for i in range(1, n + 1)]  # (s + 1)^n
        obs = PrescribedTimeObserver(a=[0.0] * n, c=[1.0] + [0.0] * (n - 1), T=4.0, m0=3, r=r,
                                     xhat0=[0.0] * n, freeze_before=FREEZE_BEFORE)
    except Exception as exc:  # noqa: BLE001
        return None, f"observer construction failed ({type(exc).__name__}: {exc})"
    return obs, ""

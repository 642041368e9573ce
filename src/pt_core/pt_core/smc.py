"""Prescribed-time sliding-mode control: Theorem 3, eqs. (34)-(36), and Remark 6.

For :math:`\\dot x_i = x_{i+1}`, :math:`\\dot x_n = u + F(x, t)` with
:math:`|F| \\le \\bar d(x)` (the paper writes the bound on F; it must bound |F|):

* before the switch (t < tp):
  :math:`s = x_n + \\phi_{n-1}(x_1..x_{n-1}, t)` (eq. 34, :math:`\\phi_{n-1}` of
  eq. 8 for the reduced order-(n-1) chain) and
  :math:`u = -\\bar d\\,\\mathrm{sign}(s) - \\dot\\phi_{n-1} - k\\mu h(s)` (eq. 36);
* after (Remark 6): :math:`s = x_n + \\sum_{i<n} l_i x_i`,
  :math:`u = -\\bar d\\,\\mathrm{sign}(s) - \\sum_{i<n} l_i x_{i+1}`, with
  :math:`l_1 + l_2 s + \\dots + l_{n-1}s^{n-2} + s^{n-1}` Hurwitz.

The bound is :math:`\\bar d(x) = c_0 + \\sum_i c_i |x_i|` (``dbar`` =
``[c_0, c_1..c_n]``).  ``boundary_layer`` > 0 replaces sign(s) by
sat(s / boundary_layer), the usual chattering remedy (0 = the paper's sign).

Note: :math:`s = z_n` of the order-n recursion, and the recursion computes
:math:`\\dot\\phi_{n-1}` exactly, so the law reuses :func:`pt_core.jet.chain_function`.
"""

from __future__ import annotations

import random
from math import comb
from typing import Any, Mapping, Sequence

import numpy as np

from .control import Law, LawSpec, check_state_length, log_uniform
from .hfunc import check_h_params, h_and_dh, h_scalar, h_shape_specs
from .jet import chain_function
from .params import ORDER, ParamSpec, doc_default
from .schedule import PHASE_POST, PHASE_PRESCRIBED, PhaseSchedule
from .validation import random_hurwitz, require_hurwitz

__all__ = ["PTSlidingMode", "default_l_gains", "LAW", "PARAMS"]


@doc_default("(s+1)^(n-1)")
def default_l_gains(n: int) -> list[float]:
    """l with l_1 + ... + s^(n-1) = (s + 1)^(n-1): binomial coefficients."""
    return [float(comb(n - 1, i - 1)) for i in range(1, n)]


K = ParamSpec("smc.k", "double", 4.0, "Gain k of Theorem 3 (k > n; the default fits n = 3).",
              lo=0.0, lo_open=True, hi=1e6)
H_A, H_B = h_shape_specs("smc", "h in Theorem 3")
DBAR = ParamSpec("smc.dbar", "double_array", doc_default("zeros(n+1)")(lambda n: [0.0] * (n + 1)),
                 "Bound |F| <= dbar = c0 + sum c_i |x_i|: [c0, c1..cn].",
                 length=lambda n: n + 1, length_text="n + 1: [c0, c1..cn]")
L = ParamSpec("smc.l", "double_array", default_l_gains,
              "Post-tp surface l_1..l_(n-1) (Remark 6), Hurwitz-checked.",
              length=lambda n: n - 1, length_text="n - 1")
BOUNDARY_LAYER = ParamSpec("smc.boundary_layer", "double", 0.0,
                           "0: sign(s); > 0: sat(s / boundary_layer).", lo=0.0, hi=1e6)
ALLOW_LOW_GAIN = ParamSpec("smc.allow_low_gain", "bool", False,
                           "Accept k <= n (outside Theorem 3).")
#: The law's parameters, as the controller declares them with ``law: smc``.
PARAMS = (K, H_A, H_B, DBAR, L, BOUNDARY_LAYER, ALLOW_LOW_GAIN)


class PTSlidingMode(Law):
    """Theorem 3 law with the Remark 6 post-tp law.

    Parameters
    ----------
    n : int
        Order, >= 1.
    tp : float
        Prescribed time.
    k : float
        Gain (k > n unless ``allow_low_gain``), used in phi_{n-1} and k mu h(s).
    h_a, h_b : float
        Shape of h.
    dbar : sequence of float
        ``[c_0, c_1..c_n]`` >= 0 of the known bound on |F|.
    l : sequence of float
        Post-tp surface gains l_1..l_{n-1} (Hurwitz-checked).
    switch_before, freeze_before : float
        Guard, see :class:`pt_core.schedule.PhaseSchedule`.
    boundary_layer : float
        0: sign(s); > 0: sat(s / boundary_layer).
    u_max : float
        Actuator limit; <= 0 means none.
    """

    def __init__(self, n: int, tp: float, k: float, h_a: float, h_b: float,
                 dbar: Sequence[float], l: Sequence[float] | None = None,  # noqa: E741
                 switch_before: float = 0.0, freeze_before: float = 0.0,
                 boundary_layer: float = 0.0, u_max: float = 0.0,
                 allow_low_gain: bool = False) -> None:
        self.n = ORDER.check(n)
        self.k = K.check(k)
        if self.k <= self.n and not ALLOW_LOW_GAIN.check(allow_low_gain):
            raise ValueError(f"smc.k: must be > order n = {self.n} (Theorem 3), got {self.k}"
                             " (set smc.allow_low_gain to override)")
        self.h_a, self.h_b = check_h_params(h_a, h_b, "smc")
        c = DBAR.check(dbar, self.n)
        if any(ci < 0 for ci in c):
            raise ValueError(f"smc.dbar: coefficients of dbar = c0 + sum c_i |x_i| must be >= 0,"
                             f" got {c}")
        self.dbar = tuple(c)
        if l is None or (isinstance(l, (list, tuple, np.ndarray)) and len(l) == 0):
            l = default_l_gains(self.n)  # noqa: E741 - Remark 6 calls them l
        lv = L.check(l, self.n)
        if self.n > 1:
            require_hurwitz("smc.l", lv[::-1], "l_1 + l_2 s + ... + l_(n-1) s^(n-2) + s^(n-1)")
        self.l = tuple(lv)
        self.boundary_layer = BOUNDARY_LAYER.check(boundary_layer)
        super().__init__(u_max)
        self.schedule = PhaseSchedule(tp, switch_before, freeze_before)
        self._chain = chain_function(self.n, 1)

    def bound(self, x: Sequence[float]) -> float:
        """dbar(x) = c_0 + sum_i c_i |x_i|."""
        s = self.dbar[0]
        for ci, xi in zip(self.dbar[1:], x):
            s += ci * abs(xi)
        return s

    def _sign(self, s: float) -> float:
        if self.boundary_layer > 0.0:
            return max(-1.0, min(1.0, s / self.boundary_layer))
        return 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)

    def surface(self, t: float, x: Sequence[float]) -> float:
        """Sliding variable s(t) of eq. (34) before the switch, Remark 6 after."""
        if self.schedule.phase(t) == PHASE_PRESCRIBED:
            z, _, _ = self._chain.scalar(self.schedule.mu(t), x, self.k, self.h_a, self.h_b)
            return z[-1]
        return x[-1] + sum(li * xi for li, xi in zip(self.l, x))

    def raw(self, t: float, x: Sequence[float]):
        """Phase, mu and u_raw of eq. (36) before the switch, Remark 6 after."""
        return self._law(t, x, self.bound(x))

    def _law(self, t: float, x: Sequence[float], dbar: float):
        """Phase, mu and u_raw of eq. (36) / Remark 6 with s built on x, bound dbar."""
        if self.schedule.phase(t) == PHASE_PRESCRIBED:
            mu = self.schedule.mu(t)
            z, _, dphi = self._chain.scalar(mu, x, self.k, self.h_a, self.h_b)
            s = z[-1]
            u_raw = (-dbar * self._sign(s) - dphi
                     - self.k * mu * h_scalar(s, self.h_a, self.h_b)[0])
            return PHASE_PRESCRIBED, mu, u_raw
        s = x[-1] + sum(li * xi for li, xi in zip(self.l, x))
        return (PHASE_POST, 0.0,
                -dbar * self._sign(s) - sum(li * xi for li, xi in zip(self.l, x[1:])))

    def error_law(self, tau: float, e: Sequence[float], x: Sequence[float], r_n: float):
        """The law on the error of a reference (:mod:`pt_core.reference`), before u_max:
        s built on e, in tau; the bound dbar(x) is on |F(x, t)|, so on the state.

        Returns
        -------
        (int, float, float)
            Phase, mu and u_raw (eq. 36 on e) + r^(n).
        """
        check_state_length(x, self.n)
        phase, mu, u_raw = self._law(tau, e, self.bound(x))
        return phase, mu, u_raw + r_n

    def raw_batch(self, t: float, x: np.ndarray) -> np.ndarray:
        """u_raw for states ``x`` of shape (n, N)."""
        c = np.asarray(self.dbar)
        dbar = c[0] + c[1:] @ np.abs(x)
        l = np.asarray(self.l)  # noqa: E741 - Remark 6 calls them l
        if self.schedule.phase(t) == PHASE_PRESCRIBED:
            mu = self.schedule.mu(t)
            z, _, dphi = self._chain.vector(mu, x, self.k, self.h_a, self.h_b)
            s = np.asarray(z[-1])
            rest = -np.asarray(dphi) - self.k * mu * h_and_dh(s, self.h_a, self.h_b)[0]
        else:
            s = x[-1] + l @ x[:-1]
            rest = -(l @ x[1:])
        sg = np.clip(s / self.boundary_layer, -1, 1) if self.boundary_layer > 0 else np.sign(s)
        return -dbar * sg + rest


def _build(p: Mapping[str, Any]) -> PTSlidingMode:
    return PTSlidingMode(p["order"], p["tp"], p["smc.k"], p["smc.h_a"], p["smc.h_b"],
                         p["smc.dbar"], p["smc.l"], boundary_layer=p["smc.boundary_layer"],
                         u_max=p["u_max"], allow_low_gain=p["smc.allow_low_gain"],
                         switch_before=p["guard.switch_before"],
                         freeze_before=p["guard.freeze_before"])


def _example(n: int, rnd: random.Random) -> dict:
    k = rnd.uniform(n + 1e-3, 100.0)
    h_a = log_uniform(rnd, 1e-3, 1e3)
    h_b = min(h_a, log_uniform(rnd, 1e-3, 1e3))
    return {"smc.k": k, "smc.h_a": h_a, "smc.h_b": h_b,
            "smc.dbar": [rnd.uniform(0.0, 10.0) for _ in range(n + 1)],
            # l_1 + l_2 s + ... + s^(n-1): ascending order
            "smc.l": random_hurwitz(rnd, n - 1)[::-1],
            "smc.boundary_layer": rnd.choice((0.0, rnd.uniform(1e-4, 1.0)))}


LAW = LawSpec("smc", "Theorem 3: prescribed-time sliding mode, Remark 6 after tp", PARAMS,
              _build, example=_example, has_tp=lambda p: True, tracks=True,
              # the same chain as the NTV law: phi_(n-1) of degree up to n - 2 in x
              max_state_exponent=lambda n: 200 // n)

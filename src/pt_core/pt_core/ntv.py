"""Nonlinear time-varying (NTV) state feedback: Theorem 1, eqs. (7)-(9), and Remark 3.

.. math::

    z = x + J_n^T\\Phi,\\quad \\Phi = J_n^T(\\dot\\Phi + z) + k\\mu^r H(z),\\quad
    u = -B^T(\\mathcal{L}_n(a) x + \\Phi) = -a\\cdot x - \\phi_n,

with :math:`\\mu = 1/(t_p - t)`.  The closed loop is
:math:`\\dot z = (J_n - J_n^T) z - k\\mu^r H(z)` (eq. 10).

* r = 0, k > 0: GUAS (near-exponential for small a, b) — :data:`PHASE_ASYMPTOTIC`.
* r = 1, k > n: PT-GUAS on [0, tp); from the switch time on, the r = 0 law
  with gain ``k_post`` (Remark 3 uses k = n + 1 before and 1 after; here both are
  parameters).

Theorem 2 (eq. 32) is this same law evaluated on the observer's estimate:
use :class:`NTVStateFeedback` with ``x = xhat``.
"""

from __future__ import annotations

import random
from typing import Any, Mapping, Sequence

import numpy as np

from .control import Law, LawSpec, log_uniform
from .hfunc import check_h_params, h_shape_specs
from .jet import chain_function
from .params import ORDER, SYSTEM_A, ParamSpec
from .schedule import PHASE_ASYMPTOTIC, PHASE_POST, PHASE_PRESCRIBED, PhaseSchedule

__all__ = ["NTVStateFeedback", "ntv_auxiliary", "LAW", "PARAMS"]

R = ParamSpec("ntv.r", "int", 1, "Exponent r of mu: 1 prescribed time (k > n), 0 asymptotic.",
              lo=0, hi=1)
K = ParamSpec("ntv.k", "double", 6.0, "Gain k of Gamma = k mu^r H(z) before tp.",
              lo=0.0, lo_open=True, hi=1e6)
K_POST = ParamSpec("ntv.k_post", "double", 1.0,
                   "Gain of the r = 0 law used from tp on (Remark 3).",
                   lo=0.0, lo_open=True, hi=1e6)
H_A, H_B = h_shape_specs("ntv")
ALLOW_LOW_GAIN = ParamSpec("ntv.allow_low_gain", "bool", False,
                           "Accept k <= n with r = 1 (outside Theorem 1).")
#: The law's parameters, as the controller declares them with ``law: ntv``.
PARAMS = (R, K, K_POST, H_A, H_B, ALLOW_LOW_GAIN)


def ntv_auxiliary(x: Sequence[float], mu: float, k: float, h_a: float, h_b: float,
                  r: int = 1):
    """The auxiliary vectors of eq. (8) at one instant.

    Parameters
    ----------
    x : sequence of float
        State, length n.
    mu : float
        Value of mu = 1/(tp - t) (ignored for r = 0).
    k, h_a, h_b : float
        Gain and shape of h.
    r : {0, 1}
        Exponent of mu.

    Returns
    -------
    (tuple, tuple, float)
        ``(z_1..z_n)``, ``(phi_1..phi_n)`` and :math:`\\dot\\phi_{n-1}`.
    """
    return chain_function(len(x), r).scalar(mu, tuple(float(v) for v in x), k, h_a, h_b)


class NTVStateFeedback(Law):
    """Theorem 1 law with the Remark 3 phase switch and sampled-data guard.

    Parameters
    ----------
    n : int
        System order, >= 1.
    a : sequence of float
        System vector (last row of A), length n.
    k : float
        Gain before the switch (r = 1 needs k > n unless ``allow_low_gain``).
    h_a, h_b : float
        Shape of h, 0 < h_b <= h_a.
    r : {0, 1}
        1: prescribed time with tp; 0: asymptotic for all t.
    tp : float, optional
        Prescribed time (needed for r = 1).
    k_post : float
        Gain of the r = 0 law used from the switch time on.
    switch_before, freeze_before : float
        Guard, see :class:`pt_core.schedule.PhaseSchedule`.
    u_max : float
        Actuator limit; <= 0 means none.
    allow_low_gain : bool
        Accept k <= n with r = 1 (outside Theorem 1's conditions).
    """

    def __init__(self, n: int, a: Sequence[float], k: float, h_a: float, h_b: float,
                 r: int = 1, tp: float | None = None, k_post: float = 1.0,
                 switch_before: float = 0.0, freeze_before: float = 0.0,
                 u_max: float = 0.0, allow_low_gain: bool = False) -> None:
        self.n = ORDER.check(n)
        self.a = tuple(SYSTEM_A.check(a, self.n))
        self.r = R.check(r)
        self.k = K.check(k)
        if self.r == 1 and self.k <= self.n and not ALLOW_LOW_GAIN.check(allow_low_gain):
            raise ValueError(
                f"ntv.k: must be > order n = {self.n} when r = 1 (Theorem 1, 2), got {self.k}"
                " (set ntv.allow_low_gain to override)")
        self.h_a, self.h_b = check_h_params(h_a, h_b, "ntv")
        self.k_post = K_POST.check(k_post)
        super().__init__(u_max)
        self.schedule = PhaseSchedule(tp, switch_before, freeze_before) if self.r == 1 else None
        if self.r == 1 and tp is None:
            raise ValueError("tp: required when ntv.r = 1")
        self._pre = chain_function(self.n, self.r)
        self._post = chain_function(self.n, 0)
        self._a_arr = np.asarray(self.a)
        self._has_a = any(v != 0.0 for v in self.a)
        self._switch_time = self.schedule.switch_time if self.schedule is not None else 0.0

    def _ax(self, x: Sequence[float]) -> float:
        s = 0.0
        for ai, xi in zip(self.a, x):
            s += ai * xi
        return s

    def law_parts(self, t: float, x: Sequence[float]):
        """Phase, mu and the auxiliary vectors used at time t (for diagnostics)."""
        if self.schedule is None:
            return PHASE_ASYMPTOTIC, 0.0, self._pre.scalar(0.0, x, self.k, self.h_a, self.h_b)
        if self.schedule.phase(t) == PHASE_PRESCRIBED:
            mu = self.schedule.mu(t)
            return PHASE_PRESCRIBED, mu, self._pre.scalar(mu, x, self.k, self.h_a, self.h_b)
        return PHASE_POST, 0.0, self._post.scalar(0.0, x, self.k_post, self.h_a, self.h_b)

    def raw(self, t: float, x: Sequence[float]):
        """Phase, mu and u_raw = -a.x - phi_n at time t (eq. 9), with the phase switch and
        guard, before u_max.

        The hot path of the controller node (its cost: docs/BENCHMARKS.md, "Laws"): the
        same branches as :meth:`law_parts`, written out, with the switch time read once.
        """
        sched = self.schedule
        if sched is None:
            phase, mu = PHASE_ASYMPTOTIC, 0.0
            phi_n = self._pre.scalar(0.0, x, self.k, self.h_a, self.h_b)[1][-1]
        elif t < self._switch_time:
            phase, mu = PHASE_PRESCRIBED, sched.mu(t)
            phi_n = self._pre.scalar(mu, x, self.k, self.h_a, self.h_b)[1][-1]
        else:
            phase, mu = PHASE_POST, 0.0
            phi_n = self._post.scalar(0.0, x, self.k_post, self.h_a, self.h_b)[1][-1]
        return phase, mu, (-phi_n - self._ax(x) if self._has_a else -phi_n)

    def error_law(self, tau: float, e: Sequence[float], x: Sequence[float], r_n: float):
        """The law on the error of a reference (:mod:`pt_core.reference`), before u_max.

        Returns
        -------
        (int, float, float)
            Phase, mu and u_raw = -a.x + r^(n) - phi_n(e, tau).
        """
        phase, mu, (_, phi, _) = self.law_parts(tau, e)
        return phase, mu, -self._ax(x) + r_n - phi[-1]

    def raw_batch(self, t: float, x: np.ndarray) -> np.ndarray:
        """u_raw for states ``x`` of shape (n, N)."""
        if self.schedule is None:
            _, phi, _ = self._pre.vector(0.0, x, self.k, self.h_a, self.h_b)
        elif self.schedule.phase(t) == PHASE_PRESCRIBED:
            _, phi, _ = self._pre.vector(self.schedule.mu(t), x, self.k, self.h_a, self.h_b)
        else:
            _, phi, _ = self._post.vector(0.0, x, self.k_post, self.h_a, self.h_b)
        return -(self._a_arr @ x) - phi[-1]


def _build(p: Mapping[str, Any]) -> NTVStateFeedback:
    return NTVStateFeedback(p["order"], p["system.a"], p["ntv.k"], p["ntv.h_a"], p["ntv.h_b"],
                            r=p["ntv.r"], tp=p["tp"], k_post=p["ntv.k_post"], u_max=p["u_max"],
                            allow_low_gain=p["ntv.allow_low_gain"],
                            switch_before=p["guard.switch_before"],
                            freeze_before=p["guard.freeze_before"])


def _example(n: int, rnd: random.Random) -> dict:
    r = rnd.choice((0, 1))
    k = rnd.uniform(n + 1e-3, 100.0) if r == 1 else log_uniform(rnd, 1e-3, 100.0)
    h_a = log_uniform(rnd, 1e-3, 1e3)
    h_b = min(h_a, log_uniform(rnd, 1e-3, 1e3))
    return {"ntv.r": r, "ntv.k": k, "ntv.h_a": h_a, "ntv.h_b": h_b,
            "ntv.k_post": log_uniform(rnd, 1e-3, 100.0)}


LAW = LawSpec("ntv", "Theorem 1/2: NTV state feedback (r = 1 prescribed time, r = 0 asymptotic)",
              PARAMS, _build, example=_example, has_tp=lambda p: p["ntv.r"] == 1, tracks=True,
              # phi_n: a polynomial of degree up to n - 1 in x times bounded derivatives of h
              max_state_exponent=lambda n: 200 // n)

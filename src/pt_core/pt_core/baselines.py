"""The laws Example 1 compares against (Fig. 2).

* :class:`LinearStateFeedback`: u = -K x.  Theorem 1 with r = 0 and h the
  identity (the a, b -> 0 limit of Property 2) is linear; its gain for order n
  is :func:`ntv_linear_limit_gains` (for n = 3: K = [k^3 + 2k, 3k^2 + 2, 3k]).
* :class:`Song2017`: the linear prescribed-time law of Song et al. (2017) as
  quoted in Example 1, generalised to order n:

  .. math::

      \\mu_0 = (t_p/(t_p - t))^{m},\\ v = t_p/(t_p - t),\\ w_1 = \\mu_0 x_1,\\
      w_1^{(i)} = \\sum_{j\\le i} \\binom{i}{j}\\mu_0^{(j)} x_{1+i-j},

      u = -\\sum_{j=1}^{n}\\binom{n}{j}\\frac{\\mu_0^{(j)}}{\\mu_0} x_{n+1-j}
          - v^{e}\\sum_{i=1}^{n-1} k_i w_1^{(i)} - k\\,s,\\quad
      s = w_1^{(n-1)} + \\sum_{i=1}^{n-1} k_i w_1^{(i-1)},

  with m = n + 1 (the paper's exponent 4 for n = 3).  The paper prints
  e = +4 ("printed" reading) and the ratio :math:`\\mu_0^{(k)}/\\mu` (read
  :math:`\\mu_0^{(k)}/\\mu_0`: the index of mu is a misprint).  We implement e = -m by default
  ("corrected" reading): then :math:`\\mu_0 v^{-m} = 1` and the closed loop is
  exactly :math:`\\dot s = -k\\mu_0 s` with
  :math:`w_1^{(n-1)} + k_{n-1}w_1^{(n-2)} + \\dots + k_1 w_1 = s`, the
  structure of Song et al.; the printed reading is extremely stiff
  (|u| ~ 5e5 near tp).  After the switch time u = 0 (the state is at the
  origin; the paper gives no post-tp law for this baseline).
"""

from __future__ import annotations

import random
from math import comb
from typing import Any, Mapping, Sequence

import numpy as np

from .control import Law, LawSpec, log_uniform
from .jet import chain_function
from .params import ORDER, ParamSpec, doc_default
from .schedule import PHASE_ASYMPTOTIC, PHASE_POST, PHASE_PRESCRIBED, PhaseSchedule

__all__ = ["ntv_linear_limit_gains", "LinearStateFeedback", "Song2017", "LINEAR_LAW",
           "SONG2017_LAW"]

LINEAR_K = ParamSpec("linear.k", "double", 0.5,
                     "k of u = -Kx with K the a,b -> 0 limit of Theorem 1 (n = 3: "
                     "[k^3+2k, 3k^2+2, 3k]).", lo=0.0, lo_open=True, hi=1e6)
LINEAR_GAINS = ParamSpec("linear.gains", "double_array", [0.0],
                         "Explicit K (length n); [0.0] = derive K from linear.k.")
SONG_K = ParamSpec("song2017.k", "double", 1.0, "Gain k of the Song et al. 2017 law.",
                   lo=0.0, lo_open=True, hi=1e6)
SONG_GAINS = ParamSpec("song2017.gains", "double_array",
                       doc_default("[0.6]*(n-1)")(lambda n: [0.6] * (n - 1)),
                       "k_1..k_(n-1) of the Song et al. 2017 law (Example 1: 0.6, 0.6).",
                       length=lambda n: n - 1, length_text="n - 1")
SONG_READING = ParamSpec("song2017.reading", "string", "corrected",
                         "Factor v^-m (corrected, default) or v^m (as printed) in the Song law.",
                         choices=("corrected", "printed"))


def ntv_linear_limit_gains(n: int, k: float) -> np.ndarray:
    """K of the r = 0 law of Theorem 1 with h(z) = z (a, b -> 0), a = 0.

    Computed by running the compiled recursion with the identity in place of h
    on the unit vectors (the law is then linear, so this is exact).
    """
    n = ORDER.check(n)
    k = LINEAR_K.check(k)
    cf = chain_function(n, 0, linear=True)
    eye = np.eye(n)
    return np.array([cf.scalar(0.0, tuple(eye[j]), k, 1.0, 1.0)[1][-1] for j in range(n)])


class LinearStateFeedback(Law):
    """u = -K x (the GUAS baseline of Example 1), no phase switch.

    Parameters
    ----------
    gains : sequence of float
        K, length n.
    u_max : float
        Actuator limit; <= 0 means none.
    """

    def __init__(self, gains: Sequence[float], u_max: float = 0.0) -> None:
        self.K = tuple(LINEAR_GAINS.check(gains))
        self.n = ORDER.check(len(self.K), where="linear.gains: length (order n)")
        super().__init__(u_max)

    def raw(self, t: float, x: Sequence[float]):
        """u_raw = -K x."""
        return PHASE_ASYMPTOTIC, 0.0, -sum(ki * xi for ki, xi in zip(self.K, x))

    def raw_batch(self, t: float, x: np.ndarray) -> np.ndarray:
        """u_raw for states of shape (n, N)."""
        return -(np.asarray(self.K) @ x)


class Song2017(Law):
    """Song et al. (2017) linear prescribed-time law, as quoted in Example 1.

    Parameters
    ----------
    n : int
        Order, >= 2.
    tp : float
        Prescribed time (Example 1 uses 6.2 s).
    k : float
        Gain of s (Example 1: 1).
    gains : sequence of float
        k_1..k_{n-1} (Example 1: k1 = k2 = 0.6); s^(n-1) + k_{n-1} s^(n-2) + ... + k_1
        should be Hurwitz.
    reading : {"corrected", "printed"}
        Exponent of v: -m (default) or +m as printed.
    switch_before, freeze_before : float
        Guard, see :class:`pt_core.schedule.PhaseSchedule`.
    u_max : float
        Actuator limit; <= 0 means none.
    """

    def __init__(self, n: int, tp: float, k: float, gains: Sequence[float],
                 reading: str = "corrected", switch_before: float = 0.0,
                 freeze_before: float = 0.0, u_max: float = 0.0) -> None:
        self.n = ORDER.check(n)
        if self.n < 2:
            raise ValueError(f"order: the Song et al. 2017 law needs n >= 2, got {self.n}")
        self.k = SONG_K.check(k)
        self.gains = tuple(SONG_GAINS.check(gains, self.n))
        self.reading = SONG_READING.check(reading)
        self.m = self.n + 1
        self.exponent = -self.m if reading == "corrected" else self.m
        self.schedule = PhaseSchedule(tp, switch_before, freeze_before)
        super().__init__(u_max)
        # mu0^(j) / mu0 = m (m+1) ... (m+j-1) / (tp - t)^j
        self._rising = [float(np.prod([self.m + i for i in range(j)])) for j in range(self.n + 1)]

    def _raw(self, t: float, x: np.ndarray):
        n, m, tp = self.n, self.m, self.schedule.tp
        # the law is defined from t = 0 on: an earlier (or -inf) time would give v = 0 and
        # v ** -m = ZeroDivisionError / OverflowError
        mu = self.schedule.mu(t if t > 0.0 else 0.0)   # 1/(tp - t), guarded
        v = tp * mu
        mu0 = v ** m
        d = [mu0 * self._rising[j] * mu ** j for j in range(n + 1)]   # mu0^(j)
        w = [sum(comb(i, j) * d[j] * x[i - j] for j in range(i + 1)) for i in range(n)]
        s = w[n - 1] + sum(self.gains[i - 1] * w[i - 1] for i in range(1, n))
        ff = sum(comb(n, j) * self._rising[j] * mu ** j * x[n - j] for j in range(1, n + 1))
        u = (-ff - v ** self.exponent * sum(self.gains[i - 1] * w[i] for i in range(1, n))
             - self.k * s)
        return u, mu

    def raw(self, t: float, x: Sequence[float]):
        """u_raw of Song et al. before the switch time, 0 after."""
        if self.schedule.phase(t) == PHASE_PRESCRIBED:
            u_raw, mu = self._raw(t, [float(v) for v in x])
            return PHASE_PRESCRIBED, mu, u_raw
        return PHASE_POST, 0.0, 0.0

    def raw_batch(self, t: float, x: np.ndarray) -> np.ndarray:
        """u_raw for states of shape (n, N)."""
        if self.schedule.phase(t) != PHASE_PRESCRIBED:
            return np.zeros(x.shape[1:])
        return self._raw(t, x)[0]


def _build_linear(p: Mapping[str, Any]) -> LinearStateFeedback:
    n = ORDER.check(p["order"])
    gains = LINEAR_GAINS.check(p["linear.gains"])
    if gains == [0.0]:
        gains = ntv_linear_limit_gains(n, p["linear.k"])
    elif len(gains) != n:
        raise ValueError(f"linear.gains: must have length {n} (order n) or be [0.0], "
                         f"got {len(gains)}")
    return LinearStateFeedback(gains, u_max=p["u_max"])


def _build_song(p: Mapping[str, Any]) -> Song2017:
    return Song2017(p["order"], p["tp"], p["song2017.k"], p["song2017.gains"],
                    reading=p["song2017.reading"], u_max=p["u_max"],
                    switch_before=p["guard.switch_before"],
                    freeze_before=p["guard.freeze_before"])


def _example_linear(n: int, rnd: random.Random) -> dict:
    if rnd.choice((True, False)):
        return {"linear.gains": [rnd.uniform(-1e3, 1e3) for _ in range(n)]}
    return {"linear.k": log_uniform(rnd, 1e-3, 10.0)}


def _example_song(n: int, rnd: random.Random) -> dict:
    return {"song2017.k": log_uniform(rnd, 1e-3, 100.0),
            "song2017.gains": [rnd.uniform(0.01, 10.0) for _ in range(n - 1)],
            "song2017.reading": rnd.choice(SONG_READING.choices)}


LINEAR_LAW = LawSpec("linear", "u = -Kx, the GUAS baseline of Example 1",
                     (LINEAR_K, LINEAR_GAINS), _build_linear, example=_example_linear)
SONG2017_LAW = LawSpec("song2017", "the linear prescribed-time law of Song et al. (2017), "
                       "baseline of Example 1", (SONG_K, SONG_GAINS, SONG_READING),
                       _build_song, example=_example_song, has_tp=lambda p: True,
                       min_order=2)

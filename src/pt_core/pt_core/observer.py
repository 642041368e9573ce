"""Prescribed-time observer of Section 4.1 (eqs. 29-31, Lemma 2, Example 2).

Plant (eq. 1 with d = 0)::

    x' = A x + B u,   y = c . x,   A = J_n + L_n(a),   B = e_n,
    c = [b_0, ..., b_{n-1}]

so that ``x_i' = x_{i+1}`` (i < n) and ``x_n' = a . x + u``.  A constant
nonsingular ``xi = M x`` brings it to the observer canonical form (eq. 29)::

    xi' = J xi + Bxi u + Dxi y,   y = xi_1,
    Bxi = [b_{n-1}, ..., b_0],   Dxi = [a_n, ..., a_1]

and the observer (eq. 30) is::

    xihat' = J xihat + Bxi u + Dxi y + g(t) (y - xihat_1).

The gains g(t) (closed form, Lemma 2's decay, the rule on ``r``) are in
:mod:`pt_core.observer_gains`; the derivation is in ``docs/observer.md``.

After T the paper does not say what the observer does (``docs/observer.md``, section 6);
``after_T`` selects ``"constant_gains"`` (``g = r``, the Luenberger observer with error
matrix Lambda) or ``"open_loop"`` (``g = 0``).  For sampled-data use the guard
parameters ``freeze_before`` and ``switch_before`` bound the gains before T (their
rule is :class:`pt_core.schedule.PhaseSchedule`'s, with T as the singular time); in
addition ``delta`` is always capped (:attr:`PrescribedTimeObserver.delta_max`) so that
no gain is ever Inf or NaN.

No ROS imports: this module is shared by the simulation and the ROS observer
node, which call the same :meth:`PrescribedTimeObserver.step`.
"""

from __future__ import annotations

import math
from typing import Iterable, List, Optional, Sequence, Tuple

import numpy as np

from .observer_gains import (MU1_MAX, M0, R, T_SPEC, check_gain_params, delta_overflow_bound,
                             frozen_rate_factor, gain_polynomials, horner_rows)
from .params import ORDER, SYSTEM_A, SYSTEM_C, ParamSpec, per_state, zeros
from .schedule import PhaseSchedule, guard_specs

__all__ = [
    "AFTER_T_CHOICES",
    "OUTPUT_HOLD_CHOICES",
    "SUBSTEPS_MAX",
    "observer_canonical_form",
    "PrescribedTimeObserver",
    "PARAMS",
]

#: Allowed values of ``after_T`` (``docs/observer.md``, section 6).
AFTER_T_CHOICES: Tuple[str, ...] = ("constant_gains", "open_loop")
#: Allowed values of ``output_hold``.
OUTPUT_HOLD_CHOICES: Tuple[str, ...] = ("linear", "zero")
#: Upper bound accepted for ``substeps``.
SUBSTEPS_MAX: int = 1000

XHAT0 = ParamSpec("xhat0", "double_array", zeros, "Initial estimate xhat(0) (length n).",
                  length=per_state, length_text="order n")
AFTER_T = ParamSpec("after_T", "string", "constant_gains",
                    "Gains from T on: constant_gains (g = r) | open_loop (g = 0).",
                    choices=AFTER_T_CHOICES)
OUTPUT_HOLD = ParamSpec("output_hold", "string", "linear",
                        "Output between samples: linear (interpolate y_k-1 -> y_k) | zero "
                        "(hold y_k-1).", choices=OUTPUT_HOLD_CHOICES)
SUBSTEPS = ParamSpec("substeps", "int", 1, "RK4 sub-steps per sample period.",
                     lo=1, hi=SUBSTEPS_MAX)
GUARD_SWITCH, GUARD_FREEZE = guard_specs(
    "switch to the after-T gains this many seconds before T.",
    "freeze the time-varying gains at their value this many seconds before T.")
#: The observer's own parameters (the observer node adds the common ones and its loop settings).
PARAMS = (T_SPEC, M0, R, XHAT0, AFTER_T, OUTPUT_HOLD, SUBSTEPS, GUARD_SWITCH, GUARD_FREEZE)

#: The rules of :meth:`PrescribedTimeObserver.step`'s arguments (signals, not parameters).
_SIGNAL = ParamSpec("signal", "double", 0.0, "A time, input or output sample.")
_STEP = ParamSpec("dt", "double", 0.0, "Step of the integration (s).", lo=0.0)


def _check_system(a: Iterable[float], c: Iterable[float]) -> Tuple[np.ndarray, np.ndarray]:
    a_arr = np.array(SYSTEM_A.check(a))
    n = ORDER.check(a_arr.size, where="system.a: length (order n)")
    c_arr = np.array(SYSTEM_C.check(c, n))
    return a_arr, c_arr


# ---------------------------------------------------------------------------
# observer canonical form (eq. 29)
# ---------------------------------------------------------------------------

def _system_matrix(a: np.ndarray) -> np.ndarray:
    n = a.size
    A = np.zeros((n, n))
    A[np.arange(n - 1), np.arange(1, n)] = 1.0
    A[n - 1, :] += a
    return A


def _observability_matrix(A: np.ndarray, c: np.ndarray) -> np.ndarray:
    n = c.size
    O = np.empty((n, n))  # noqa: E741 - the observability matrix O of the text
    row = c.astype(float).copy()
    for k in range(n):
        O[k] = row
        row = row @ A
    return O


def observer_canonical_form(a: Iterable[float],
                            c: Iterable[float]) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Transformation to the observer canonical form, eq. (29).

    Parameters
    ----------
    a : array_like, shape (n,)
        ``[a_1, ..., a_n]``; the last row of ``A = J_n + L_n(a)`` (eq. 1),
        i.e. ``x_n' = a . x + u``.
    c : array_like, shape (n,)
        Output row ``C = [b_0, ..., b_{n-1}]``, ``y = c . x``.

    Returns
    -------
    M : numpy.ndarray, shape (n, n)
        ``xi = M x``; ``M = O_xi^{-1} O_x`` with ``O_x = [c; cA; ...; cA^(n-1)]``
        and ``O_xi`` the same for ``(J + Dxi e_1^T, e_1^T)``.  Then
        ``M A M^-1 = J + Dxi e_1^T``, ``M B = Bxi``, ``c M^-1 = e_1^T``.
    Bxi : numpy.ndarray, shape (n,)
        ``[b_{n-1}, ..., b_0]`` (the script B of eq. 29).
    Dxi : numpy.ndarray, shape (n,)
        ``[a_n, ..., a_1]`` (the script D of eq. 29).

    Raises
    ------
    ValueError
        ``system.a`` / ``system.c`` not finite or of the wrong length, or
        ``system.c``: ``(A, c)`` not observable.
    """
    a_arr, c_arr = _check_system(a, c)
    n = a_arr.size
    A = _system_matrix(a_arr)
    O_x = _observability_matrix(A, c_arr)
    rank = int(np.linalg.matrix_rank(O_x))
    if rank < n:
        raise ValueError(
            f"system.c: (A, c) must be observable (rank of [c; cA; ...; cA^(n-1)] = n = {n}), "
            f"got rank {rank} for c = {c_arr.tolist()}, a = {a_arr.tolist()}")
    Dxi = a_arr[::-1].copy()
    Bxi = c_arr[::-1].copy()
    A_xi = _system_matrix(np.zeros(n))
    A_xi[:, 0] += Dxi
    e1 = np.zeros(n)
    e1[0] = 1.0
    O_xi = _observability_matrix(A_xi, e1)  # unit lower triangular
    M = np.linalg.solve(O_xi, O_x)
    return M, Bxi, Dxi


# ---------------------------------------------------------------------------
# the observer
# ---------------------------------------------------------------------------

class PrescribedTimeObserver:
    """Prescribed-time observer, eq. (30), with a sampled-data guard.

    Parameters
    ----------
    a : array_like, shape (n,)
        ``[a_1, ..., a_n]``, last row of ``A`` (eq. 1).
    c : array_like, shape (n,)
        ``[b_0, ..., b_{n-1}]``, ``y = c . x``; ``(A, c)`` must be observable.
    T : float
        Prescribed convergence time of the estimation error, > 0 (Lemma 2).
    m0 : int
        Integer >= 1; the error decays like ``mu1^-(m0+1)`` (Lemma 2).
    r : array_like, shape (n,)
        ``s^n + r_1 s^(n-1) + ... + r_n`` Hurwitz
        (:func:`pt_core.observer_gains.check_gain_params`).
    xhat0 : array_like, shape (n,)
        Initial estimate in x coordinates.
    after_T : {"constant_gains", "open_loop"}
        Gains from the switch on: ``g = r`` or ``g = 0``.
    freeze_before : float
        Seconds, ``0 <= freeze_before < T``.  Before the switch the
        time-varying gains are evaluated at ``min(t, T - freeze_before)``.
    switch_before : float
        Seconds, ``0 <= switch_before < T``.  From ``t >= T - switch_before``
        on the after-T gains are used (always from ``t >= T``).
    output_hold : {"linear", "zero"}
        How :meth:`step` reconstructs y between samples.
    substeps : int
        RK4 sub-steps per :meth:`step`, in ``[1, 1000]``.

    Attributes
    ----------
    n : int
        Order.
    M, Minv : numpy.ndarray
        ``xi = M x`` and its inverse (read-only).
    Bxi, Dxi : numpy.ndarray
        Vectors of eq. (29) (read-only).
    T, m0, r, after_T, freeze_before, switch_before, output_hold, substeps
        The validated parameters.
    gain_poly : numpy.ndarray, shape (n, n + 1)
        :func:`pt_core.observer_gains.gain_polynomials` (read-only).
    schedule : PhaseSchedule
        The guard with T as the singular time.
    t_switch : float
        ``T - switch_before``: first time of phase ``"after_T"``.
    t_freeze : float
        ``T - freeze_before``: the gains are frozen from here to the switch.
    delta_max : float
        Hard cap on ``delta = 1 / (T - t)``: ``min(MU1_MAX / T, overflow bound)``.
    rate_factor : float
        :func:`pt_core.observer_gains.frozen_rate_factor` ``(n, m0)``: the frozen error
        dynamics at
        ``delta`` have rates up to about ``rate_factor * delta``.
    """

    def __init__(self, a: Iterable[float], c: Iterable[float], T: float, m0: int,
                 r: Iterable[float], xhat0: Iterable[float],
                 after_T: str = "constant_gains", freeze_before: float = 0.0,
                 switch_before: float = 0.0, output_hold: str = "linear",
                 substeps: int = 1) -> None:
        M, Bxi, Dxi = observer_canonical_form(a, c)
        n = M.shape[0]
        T_v, m0_v, r_v = check_gain_params(n, T_SPEC.check(T), m0, r)
        xhat0_v = np.array(XHAT0.check(xhat0, n))
        self.after_T: str = AFTER_T.check(after_T)
        self.output_hold: str = OUTPUT_HOLD.check(output_hold)
        self.schedule = PhaseSchedule(T_v, switch_before, freeze_before, time_name="T")
        fb, sb = self.schedule.freeze_before, self.schedule.switch_before
        self.substeps: int = SUBSTEPS.check(substeps)

        self.n: int = n
        self.T: float = T_v
        self.m0: int = m0_v
        self.p: int = m0_v + n
        self.freeze_before: float = fb
        self.switch_before: float = sb
        self.t_switch: float = self.schedule.switch_time
        self.t_freeze: float = T_v - fb

        Minv = np.linalg.inv(M)
        P = gain_polynomials(n, m0_v, r_v)
        self.delta_max: float = min(MU1_MAX / T_v, delta_overflow_bound(P))
        self.rate_factor: float = frozen_rate_factor(n, m0_v)
        for arr in (M, Minv, Bxi, Dxi, r_v, P):
            arr.setflags(write=False)
        self.M: np.ndarray = M
        self.Minv: np.ndarray = Minv
        self.Bxi: np.ndarray = Bxi
        self.Dxi: np.ndarray = Dxi
        self.r: np.ndarray = r_v
        self.gain_poly: np.ndarray = P

        # plain-float copies used by the integrator (deterministic, no BLAS)
        self._M = M.tolist()
        self._Minv = Minv.tolist()
        self._Bxi = Bxi.tolist()
        self._Dxi = Dxi.tolist()
        self._P = P.tolist()
        self._g_after = r_v.tolist() if self.after_T == "constant_gains" else [0.0] * n
        self._xhat0 = xhat0_v.copy()
        self._xi: List[float] = []
        self.reset()

    # -- gains ------------------------------------------------------------
    def _gains_list(self, t: float) -> List[float]:
        t = float(t)
        if math.isnan(t):
            raise ValueError("t: must not be NaN")
        if t >= self.t_switch or t >= self.T:
            return list(self._g_after)
        te = t if t > 0.0 else 0.0
        if te > self.t_freeze:
            te = self.t_freeze
        gap = self.T - te
        delta = 1.0 / gap if gap > 0.0 else self.delta_max
        if delta > self.delta_max:
            delta = self.delta_max
        return horner_rows(self._P, delta)

    def gains(self, t: float) -> np.ndarray:
        """Guarded gains ``[g_1, ..., g_n]`` used at time ``t``.

        ``t < 0`` is treated as 0.  Before ``t_switch`` the prescribed-time
        gains of eq. (30) at ``min(t, T - freeze_before)`` with ``delta``
        capped at :attr:`delta_max`; from ``t_switch`` (and always from T)
        on, the after-T gains (``r`` or 0).  Never Inf or NaN.

        Parameters
        ----------
        t : float
            Time (not NaN; +-inf allowed).

        Returns
        -------
        numpy.ndarray, shape (n,)
        """
        return np.array(self._gains_list(t))

    def phase(self, t: float) -> str:
        """``"prescribed_time"`` for ``t < T - switch_before``, else ``"after_T"``."""
        t = float(t)
        if math.isnan(t):
            raise ValueError("t: must not be NaN")
        return "after_T" if (t >= self.t_switch or t >= self.T) else "prescribed_time"

    def frozen_error_eigenvalues(self, t: float) -> np.ndarray:
        """Eigenvalues of ``J - g(t) e_1^T`` with the guarded gains at ``t``.

        The roots of ``s^n + g_1 s^(n-1) + ... + g_n``: the error dynamics
        (eq. 31) with the gains frozen at their value at ``t``.  ``h`` times
        the largest magnitude must lie inside RK4's stability region for
        :meth:`step` to be stable there.
        """
        return np.roots(np.concatenate(([1.0], self._gains_list(t))))

    # -- state ------------------------------------------------------------
    def reset(self, xhat0: Optional[Iterable[float]] = None) -> None:
        """Set ``xihat = M xhat0`` (the constructor's ``xhat0`` if None)."""
        if xhat0 is None:
            x0 = self._xhat0.tolist()
        else:
            x0 = XHAT0.check(xhat0, self.n)
        self._xi = _matvec(self._M, x0)

    @property
    def xihat(self) -> np.ndarray:
        """Current estimate in xi coordinates (a copy)."""
        return np.array(self._xi)

    @property
    def xhat(self) -> np.ndarray:
        """Current estimate in x coordinates, ``Minv @ xihat``."""
        return np.array(_matvec(self._Minv, self._xi))

    # -- dynamics ---------------------------------------------------------
    def _rhs_list(self, t: float, xi: Sequence[float], u: float, y: float) -> List[float]:
        g = self._gains_list(t)
        innov = y - xi[0]
        n = self.n
        out = [0.0] * n
        for i in range(n):
            nxt = xi[i + 1] if i + 1 < n else 0.0
            out[i] = nxt + self._Bxi[i] * u + self._Dxi[i] * y + g[i] * innov
        return out

    def rhs(self, t: float, xihat: Iterable[float], u: float, y: float) -> np.ndarray:
        """Right-hand side of eq. (30) in xi coordinates with the guarded gains.

        ``J xihat + Bxi u + Dxi y + g(t) (y - xihat_1)``.

        Parameters
        ----------
        t : float
        xihat : array_like, shape (n,)
        u, y : float
            Input and measured output at ``t``.

        Returns
        -------
        numpy.ndarray, shape (n,)
        """
        xi = [float(v) for v in xihat]
        if len(xi) != self.n:
            raise ValueError(f"xihat: must have length {self.n} (order n), got {len(xi)}")
        return np.array(self._rhs_list(t, xi, float(u), float(y)))

    def step(self, t0: float, dt: float, u: float, y0: float, y1: float) -> np.ndarray:
        """Advance the estimate from ``t0`` to ``t0 + dt`` (classic RK4).

        ``u`` is held constant; y is interpolated linearly between ``y0`` (at
        ``t0``) and ``y1`` (at ``t0 + dt``) if ``output_hold == "linear"``,
        held at ``y0`` if ``"zero"``.  ``substeps`` equal RK4 sub-steps.
        Pure float arithmetic in a fixed order, so the result is bit-for-bit
        reproducible (the ROS node and the simulation call this method).

        Parameters
        ----------
        t0 : float
            Start time.
        dt : float
            Step, >= 0 (0 leaves the state unchanged).
        u : float
            Input over the step.
        y0, y1 : float
            Output samples at ``t0`` and ``t0 + dt``.

        Returns
        -------
        numpy.ndarray, shape (n,)
            New estimate in x coordinates (:attr:`xhat`).
        """
        t0 = _SIGNAL.check(t0, where="t0")
        dt = _STEP.check(dt)
        u = _SIGNAL.check(u, where="u")
        y0 = _SIGNAL.check(y0, where="y0")
        y1 = _SIGNAL.check(y1, where="y1")
        N = self.substeps
        h = dt / N
        dy = (y1 - y0) if self.output_hold == "linear" else 0.0
        xi = self._xi
        n = self.n
        f = self._rhs_list
        # A sub-step that starts before the switch to the after-T gains keeps the
        # prescribed-time gains in all its RK4 stages (the switch happens on a step
        # boundary): mixing both gain sets within one step would put a spike into the
        # estimation error at T (1e-5 in Example 2).
        t_sw = min(self.t_switch, self.T)
        last_pre = math.nextafter(t_sw, -math.inf)
        for k in range(N):
            ta = t0 + k * h
            tm = ta + 0.5 * h
            tb = t0 + dt if k == N - 1 else t0 + (k + 1) * h
            if ta < t_sw:
                tm = min(tm, last_pre)
                tb = min(tb, last_pre)
            ya = y0 + dy * (k / N)
            ym = y0 + dy * ((k + 0.5) / N)
            yb = y0 + dy * ((k + 1) / N)
            k1 = f(ta, xi, u, ya)
            x2 = [xi[i] + 0.5 * h * k1[i] for i in range(n)]
            k2 = f(tm, x2, u, ym)
            x3 = [xi[i] + 0.5 * h * k2[i] for i in range(n)]
            k3 = f(tm, x3, u, ym)
            x4 = [xi[i] + h * k3[i] for i in range(n)]
            k4 = f(tb, x4, u, yb)
            xi = [xi[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                  for i in range(n)]
        self._xi = xi
        return self.xhat


def _matvec(A: Sequence[Sequence[float]], x: Sequence[float]) -> List[float]:
    """``A @ x`` with a fixed left-to-right summation order."""
    out = []
    for row in A:
        acc = 0.0
        for aij, xj in zip(row, x):
            acc += aij * xj
        out.append(acc)
    return out

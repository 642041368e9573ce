"""PrescribedTimeObserver.step, the observer's RK4 integrator, against solve_ivp.

The reference is eq. (30) in observer coordinates written out here,
``xi' = J xi + Bxi u + Dxi y + g(t) (y - xi_1)`` with ``Bxi = c`` reversed and
``Dxi = a`` reversed (eq. 29; ``test_observer.py`` checks these against
``M A M^-1``), the gains of Example 2's printed closed form (n = 2), y interpolated
linearly between the two samples exactly as ``step`` does (``output_hold: linear``), and
the output of a known plant trajectory (matrix exponential).  ``solve_ivp`` (DOP853,
rtol 1e-12) integrates that ODE; across a change of gains (T, or ``t_switch``) the
reference is split there, so each piece is smooth.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from pt_core.observer import PrescribedTimeObserver

A_SYS = np.array([-2.0, -1.0])      # x2' = -2 x1 - x2 + u: M is not the identity
C = np.array([1.0, 0.5])
T, M0, R = 4.0, 3, np.array([1.0, 1.0])
U = 0.6
X0 = np.array([4.0, -3.0])


def example2_gains(t: float) -> np.ndarray:
    """Example 2's printed g1, g2 (n = 2), mu1 = T / (T - t)."""
    mu1 = T / (T - t)
    return np.array([R[0] + 2.0 * (M0 + 2) / T * mu1,
                     R[1] + R[0] * (M0 + 2) / T * mu1 + (M0 + 1) * (M0 + 2) / T**2 * mu1**2])


def plant_x(t: float) -> np.ndarray:
    """x(t) of x' = A x + B u from X0 with u = U held (augmented matrix exponential)."""
    n = A_SYS.size
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = np.eye(n, k=1)
    M[n - 1, :n] += A_SYS
    M[n - 1, n] = U
    return (expm(M * t) @ np.append(X0, 1.0))[:n]


def y_of(t: float) -> float:
    return float(C @ plant_x(t))


def reference_xi(xi0, t0: float, dt: float, pieces) -> np.ndarray:
    """eq. (30) over [t0, t0 + dt] by solve_ivp, one call per ``(ta, tb, gains)`` piece,
    y linear between y(t0) and y(t0 + dt).
    """
    y0, y1 = y_of(t0), y_of(t0 + dt)
    b_xi, d_xi = C[::-1], A_SYS[::-1]
    s = np.array(xi0, dtype=float)
    for ta, tb, gains in pieces:
        def f(t, xi, gains=gains):
            y = y0 + (y1 - y0) * (t - t0) / dt
            return np.append(xi[1:], 0.0) + b_xi * U + d_xi * y + gains(t) * (y - xi[0])
        sol = solve_ivp(f, (ta, tb), s, method="DOP853", rtol=1e-12, atol=1e-14)
        assert sol.success
        s = sol.y[:, -1]
    return s


def observer_step(t0: float, dt: float, xhat0, **kw) -> tuple[np.ndarray, np.ndarray]:
    """(xihat before, xihat after) one ``step`` over [t0, t0 + dt] from ``xhat0``."""
    obs = PrescribedTimeObserver(A_SYS, C, T, M0, R, xhat0, **kw)
    before = obs.xihat
    obs.step(t0, dt, U, y_of(t0), y_of(t0 + dt))
    return before, obs.xihat


def test_step_away_from_T_is_fourth_order_against_solve_ivp():
    """A step well before T with time-varying gains and output: the error against the
    reference falls by ~16 per halving of the sub-step (RK4), so every stage is taken at
    the right time with the right interpolated y.
    """
    t0, dt = 1.0, 0.2
    xhat0 = plant_x(t0) + np.array([0.5, -0.8])
    errs = []
    for substeps in (4, 8, 16):
        before, after = observer_step(t0, dt, xhat0, substeps=substeps)
        ref = reference_xi(before, t0, dt, [(t0, t0 + dt, example2_gains)])
        errs.append(np.max(np.abs(after - ref)))
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 14.5) & (ratios < 18.5)), ratios   # measured 17.1, 16.5
    assert errs[0] < 1.5e-5     # measured 4.4e-6
    assert errs[-1] < 5e-8      # measured 1.5e-8


# The step that straddles the switch.  Dyadic times, so that T and t_switch fall exactly on
# a sub-step boundary; the gains are frozen from T - FREEZE on (the sampled-data guard), so
# the rate of the error dynamics there is about 7.2 / FREEZE = 463 1/s and a sub-step of
# 2^-12 s keeps RK4 well inside its stability region (h * rate = 0.11).
FREEZE = 2.0**-6
DT = 2.0**-9


def _pre(t: float) -> np.ndarray:
    """The prescribed-time gains as the guard applies them: frozen at T - FREEZE."""
    return example2_gains(min(t, T - FREEZE))


def _after(t: float) -> np.ndarray:
    return R          # after_T: constant_gains


@pytest.mark.parametrize("switch_before, t0, bound", [
    # the step [T - dt/2, T + dt/2]: T is the end of its 4th of 8 sub-steps
    pytest.param(0.0, T - DT / 2, 2e-8, id="T_inside_the_step"),        # measured 4.6e-9
    # the step [T - dt, T] of a sample grid through T: the switch is its end
    pytest.param(0.0, T - DT, 2e-8, id="step_ends_at_T"),               # measured 5.8e-9
    # switch_before = 2^-7: t_switch = T - 2^-7 is the end of the 4th sub-step
    pytest.param(2.0**-7, T - 2.0**-7 - DT / 2, 2e-8,
                 id="t_switch_inside_the_step"),                        # measured 4.6e-9
])
def test_step_straddling_the_switch_matches_the_split_reference(switch_before, t0, bound):
    """One step containing the switch (T, or t_switch = T - switch_before) against the
    same interval integrated by solve_ivp up to the switch with the prescribed-time gains
    and after it with the after-T gains.  Every RK4 stage of a sub-step that ends at the
    switch must use the prescribed-time gains (their limit at the switch, not the after-T
    gains): with the after-T gains in its last stages the error is 5e-5, not 5e-9.
    """
    t_sw = T - switch_before
    xhat0 = plant_x(t0) + np.array([0.01, -0.02])
    before, after = observer_step(t0, DT, xhat0, freeze_before=FREEZE,
                                  switch_before=switch_before, substeps=8)
    pieces = [(t0, t_sw, _pre)] + ([(t_sw, t0 + DT, _after)] if t_sw < t0 + DT else [])
    ref = reference_xi(before, t0, DT, pieces)
    err = np.max(np.abs(after - ref))
    assert err < bound, err
    # the step does move the estimate by far more than the error allowed
    assert np.max(np.abs(ref - before)) > 1e4 * bound


def test_switch_inside_a_sub_step_takes_effect_at_its_end():
    """t_switch strictly inside a sub-step: that sub-step keeps the prescribed-time gains
    in all its stages (the switch happens on a sub-step boundary, observer.step), so the
    reference switches at the end of that sub-step.
    """
    switch_before, substeps = 2.0**-7, 4
    t_sw = T - switch_before
    t0 = t_sw - DT * 3 / 16                      # t_switch 3/4 into the first sub-step
    h = DT / substeps
    k = math.floor((t_sw - t0) / h)
    assert t0 + k * h < t_sw < t0 + (k + 1) * h
    split = t0 + (k + 1) * h
    xhat0 = plant_x(t0) + np.array([0.01, -0.02])
    before, after = observer_step(t0, DT, xhat0, freeze_before=FREEZE,
                                  switch_before=switch_before, substeps=substeps)
    ref = reference_xi(before, t0, DT, [(t0, split, _pre), (split, t0 + DT, _after)])
    err = np.max(np.abs(after - ref))
    assert err < 2e-7, err       # measured 5.1e-8 (sub-step 2^-11 s: h * rate = 0.23)

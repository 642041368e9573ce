"""Closed-loop simulation: sampled-data (as the ROS loop runs), continuous, batch.

Sampled-data mode, sample k at t_k = k / rate_hz (:func:`sample_time`):

1. the plant measures y_k = c.x_k + eta_k;
2. the observer (if any) integrates its model over [t_{k-1}, t_k] with
   u_{k-1} held and y between y_{k-1} and y_k (its ``output_hold``), giving
   xhat_k (xhat_0 is its initial estimate);
3. the controller computes u_k = law(t_k, x_k or xhat_k);
4. the plant integrates over [t_k, t_k + 1/rate_hz] with u_k held (RK4
   sub-steps).

The ROS nodes run exactly these calls, one node per step, so a lockstep run
reproduces :func:`simulate_sampled` to round-off.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Optional

import numpy as np

from .config import ClosedLoopConfig, build_controller, build_observer, build_plant
from .nodes import resolve_params
from .reference import Tracking, continue_controller

__all__ = ["sample_time", "sample_index", "unique_samples", "Trajectory", "simulate_sampled",
           "simulate_continuous", "simulate_batch"]


def sample_time(k: int, rate_hz: float) -> float:
    """Time of sample k: ``k / rate_hz`` (computed this way everywhere)."""
    return k / rate_hz


def sample_index(t: float, rate_hz: float) -> int:
    """The sample k taken at time t (:func:`sample_time` inverted); for a duration, the
    number of sample periods it spans, i.e. the index of the episode's last sample.
    """
    return int(round(t * rate_hz))


def unique_samples(t, values, strict: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """One sample per sample time, in time order: the first copy of each.

    A lockstep re-send repeats a sample with the same values; the u = 0 a controller sends
    when it is deactivated repeats the time of its last control with another value.

    Parameters
    ----------
    t : (N,) array_like
        Sample times, in any order.
    values : (N, M) array, or a sequence of N rows
        The values of each sample; of a sequence only the rows kept are read (all of them
        with ``strict``).
    strict : bool
        Refuse a time that is repeated with other values.

    Returns
    -------
    t : (K,) array
        The distinct sample times, ascending.
    values : (K, M) array
        The first copy of each.

    Raises
    ------
    ValueError
        With ``strict``: a sample time repeated with other values (both are named).
    """
    t = np.asarray(t, dtype=float)
    times, first = np.unique(t, return_index=True)
    if isinstance(values, np.ndarray):
        kept = values[first]
    else:
        kept = np.array([values[i] for i in first], dtype=float)
    if strict:
        for i, k in enumerate(np.searchsorted(times, t)):
            row = np.asarray(values[i], dtype=float)
            if i != first[k] and not np.array_equal(row, kept[k], equal_nan=True):
                raise ValueError(f"sample t = {float(t[i])!r} received twice with different "
                                 f"values: {kept[k].tolist()} and {row.tolist()}")
    return times, kept


@dataclass
class Trajectory:
    """A simulated or recorded closed-loop run.

    Attributes
    ----------
    t : (N,) array
        Sample times.
    x : (N, n) array
        States.
    u : (N,) array
        Controls (u[k] is held on [t_k, t_{k+1})).
    y : (N,) array
        Measured outputs.
    xhat : (N, n) array or None
        Estimates when an observer runs.
    phase, mu : (N,) arrays
        Controller phase and mu used.
    ref : (N, n) array or None
        With a reference (:mod:`pt_core.reference`): r, r', .., r^(n-1) at each sample, so
        that the error is ``x - ref``.
    segment_start : (N,) array or None
        With a reference: the start of the segment each sample belongs to.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    y: np.ndarray
    xhat: Optional[np.ndarray] = None
    phase: np.ndarray = field(default_factory=lambda: np.zeros(0))
    mu: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ref: Optional[np.ndarray] = None
    segment_start: Optional[np.ndarray] = None


def simulate_sampled(cfg: ClosedLoopConfig, duration: float | None = None,
                     changes: Mapping[int, Mapping[str, Mapping[str, Any]]] | None = None
                     ) -> Trajectory:
    """Run the sampled-data loop of ``cfg`` for ``duration`` (default: plant ``duration``).

    Parameters
    ----------
    cfg : ClosedLoopConfig
    duration : float, optional
    changes : mapping, optional
        ``{k: {"controller": {name: value}}}``: parameter changes that take effect at sample
        k, as a ``ros2 param set`` does in the nodes (the controller is rebuilt before it
        computes u_k; the estimate of an observer carries over; a changed
        ``reference.setpoint`` begins a new segment at t_k).
    """
    plant, x = build_plant(cfg.plant)
    ctrl = build_controller(cfg.controller)
    changes = dict(changes or {})
    params = {"controller": dict(cfg.controller), "observer": dict(cfg.observer)}
    obs = build_observer(cfg.observer) if cfg.uses_observer else None
    rate = cfg.plant["rate_hz"]
    dt = 1.0 / rate
    steps = sample_index(cfg.plant["duration"] if duration is None else duration, rate)
    n = plant.n
    T = np.empty(steps + 1)
    X = np.empty((steps + 1, n))
    U = np.empty(steps + 1)
    Y = np.empty(steps + 1)
    XH = np.empty((steps + 1, n)) if obs else None
    PH = np.empty(steps + 1, dtype=int)
    MU = np.empty(steps + 1)
    tracks = isinstance(ctrl, Tracking) or any(
        "reference.setpoint" in c.get("controller", {}) for c in changes.values())
    R = np.zeros((steps + 1, n)) if tracks else None
    S = np.zeros(steps + 1) if tracks else None
    t_prev = y_prev = u_prev = 0.0
    for k in range(steps + 1):
        t = sample_time(k, rate)
        if k in changes:
            ctrl, obs = _apply_changes(changes[k], params, ctrl, obs)
        y = plant.output(x, k, t)
        fb = x
        if obs is not None:
            xh = obs.xhat if k == 0 else obs.step(t_prev, t - t_prev, u_prev, y_prev, y)
            XH[k] = xh
            fb = xh
        out = ctrl.compute(t, tuple(fb.tolist()))
        T[k], X[k], U[k], Y[k], PH[k], MU[k] = t, x, out.u, y, out.phase, out.mu
        if tracks and isinstance(ctrl, Tracking):
            R[k], S[k] = ctrl.last_r[:n], ctrl.last_segment.start
        if k < steps:
            x = plant.step(x, out.u, t, dt)
        t_prev, y_prev, u_prev = t, y, out.u
    return Trajectory(T, X, U, Y, XH, PH, MU, R, S)


def _apply_changes(change: Mapping[str, Mapping[str, Any]], params: dict, ctrl, obs):
    """The controller and observer after a parameter change (the nodes' post-set step)."""
    unknown = set(change) - {"controller", "observer"}
    if unknown:
        raise ValueError(f"changes: only controller and observer parameters, got {unknown}")
    if "controller" in change:
        old = params["controller"]
        params["controller"] = resolve_params("controller", {**old, **change["controller"]})
        ctrl = continue_controller(ctrl, build_controller(params["controller"]), old,
                                   params["controller"])
    if "observer" in change and obs is not None:
        params["observer"] = resolve_params("observer",
                                            {**params["observer"], **change["observer"]})
        xhat = obs.xhat
        obs = build_observer(params["observer"])
        obs.reset(xhat)
    return ctrl, obs


def simulate_continuous(cfg: ClosedLoopConfig, t_end: float, t_eval: np.ndarray | None = None,
                        rtol: float = 1e-10, atol: float = 1e-13,
                        method: str = "Radau") -> Trajectory:
    """Continuous-time reference with :func:`scipy.integrate.solve_ivp`.

    The control is evaluated continuously (no hold); the integration is split
    at the controller's switch time (and the observer's) so that no step
    straddles a law change (and at each segment of a reference, which begins at its
    scheduled time itself: there are no samples).  Gaussian noise is not supported.
    """
    from scipy.integrate import solve_ivp

    plant, x0 = build_plant(cfg.plant)
    ctrl = build_controller(cfg.controller)
    ref = None
    if isinstance(ctrl, Tracking):
        ctrl = ctrl.continuous()
        ref = ctrl.reference
    obs = build_observer(cfg.observer) if cfg.uses_observer else None
    n = plant.n
    noise = plant.noise

    def u_of(t, s):
        fb = s[:n] if obs is None else obs.Minv @ s[n:]
        return ctrl.compute(t, tuple(fb.tolist()))

    def rhs(t, s):
        x = s[:n]
        out = u_of(t, s)
        dx = plant.rhs(t, x, out.u)
        if obs is None:
            return dx
        y = float(plant.c @ x) + noise.continuous(t)
        return np.concatenate([dx, obs.rhs(t, s[n:], out.u, y)])

    breaks = [0.0]
    sched = getattr(ctrl, "schedule", None)
    starts = [0.0] + (ref.breaks(t_end) if ref is not None else [])
    for tb in ([s0 + sched.switch_time for s0 in starts] if sched is not None else []) + \
              starts + ([obs.T - obs.switch_before, obs.T] if obs is not None else []):
        if 0.0 < tb < t_end:
            breaks.append(tb)
    breaks = sorted(set(breaks)) + [t_end]
    s0 = x0 if obs is None else np.concatenate([x0, obs.xihat])
    ts, ss = [], []
    for lo, hi in zip(breaks[:-1], breaks[1:]):
        te = None if t_eval is None else t_eval[(t_eval >= lo) & (t_eval <= hi)]
        if ref is not None:  # the interval's own segment, also at its end point
            ref.pin = None
            ref.pin = ref.segment(0.5 * (lo + hi))
        sol = solve_ivp(rhs, (lo, hi), s0, method=method, rtol=rtol, atol=atol,
                        t_eval=te, dense_output=False)
        if not sol.success:
            raise RuntimeError(f"continuous reference failed on [{lo}, {hi}]: {sol.message}")
        ts.append(sol.t)
        ss.append(sol.y.T)
        s0 = sol.y[:, -1]
    if ref is not None:
        ref.pin = None
    t = np.concatenate(ts)
    s = np.concatenate(ss)
    t, idx = np.unique(t, return_index=True)
    s = s[idx]
    outs, R, S = [], [], []
    for ti, si in zip(t, s):
        outs.append(u_of(ti, si))
        if ref is not None:
            R.append(ctrl.last_r[:n])
            S.append(ctrl.last_segment.start)
    x = s[:, :n]
    xhat = None if obs is None else (obs.Minv @ s[:, n:].T).T
    y = x @ plant.c
    return Trajectory(t, x, np.array([o.u for o in outs]), y, xhat,
                      np.array([o.phase for o in outs]), np.array([o.mu for o in outs]),
                      np.array(R) if ref is not None else None,
                      np.array(S) if ref is not None else None)


def simulate_batch(cfg: ClosedLoopConfig, x0s: np.ndarray,
                   duration: float | None = None, record_every: int = 1):
    """Run many initial conditions at once (state feedback, sampled-data).

    Parameters
    ----------
    cfg : ClosedLoopConfig
        Must use ``feedback: state``.
    x0s : (n, N) array
        Initial conditions, one per column.
    duration : float, optional
        Defaults to the plant's ``duration``.
    record_every : int
        Keep every this-many samples.

    Returns
    -------
    (t, x, u)
        ``t`` (M,), ``x`` (M, n, N), ``u`` (M, N).
    """
    if cfg.uses_observer:
        raise ValueError("feedback: batch mode runs state feedback only")
    plant, _ = build_plant(cfg.plant)
    ctrl = build_controller(cfg.controller)
    rate = cfg.plant["rate_hz"]
    dt = 1.0 / rate
    steps = sample_index(cfg.plant["duration"] if duration is None else duration, rate)
    x = np.array(x0s, dtype=float)
    ts, xs, us = [], [], []
    for k in range(steps + 1):
        t = sample_time(k, rate)
        u = ctrl.compute_batch(t, x)
        if k % record_every == 0 or k == steps:
            ts.append(t)
            xs.append(x.copy())
            us.append(np.broadcast_to(u, x.shape[1:]).copy())
        if k < steps:
            x = plant.step(x, u, t, dt)
    return np.array(ts), np.array(xs), np.array(us)


def last_sample_before(t: np.ndarray, tp: float) -> int:
    """Index of the last sample with t < tp."""
    idx = np.nonzero(t < tp)[0]
    return int(idx[-1]) if idx.size else 0


"""Figures of merit of a closed-loop run (written to ``metrics.json`` by ``pt-sim``)."""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from .simulate import Trajectory

__all__ = ["compute_metrics"]


def _settle_time(t: np.ndarray, norm: np.ndarray, tol: float) -> Optional[float]:
    above = np.nonzero(norm >= tol)[0]
    if above.size == 0:
        return float(t[0])
    if above[-1] == t.size - 1:
        return None  # never settles within the run
    return float(t[above[-1] + 1])


def compute_metrics(tr: Trajectory, tp: float | None, T: float | None = None) -> dict:
    """Metrics of a sampled run.

    Parameters
    ----------
    tr : Trajectory
        Sampled run (u[k] held on [t_k, t_{k+1})).
    tp : float or None
        Prescribed time; None for asymptotic laws (then "before tp" means the whole run).
    T : float, optional
        Observer's prescribed time.

    Returns
    -------
    dict
        ``norm_x_at_tp`` (||x|| at the last sample before tp), ``max_abs_u`` and
        ``int_u2`` (over [0, tp)), ``settle_time_1e-3`` (first t after which
        ||x|| stays below 1e-3, None if it never does), ``final_norm_x``,
        ``max_abs_u_all``, ``finite`` (no NaN/Inf anywhere), and with an
        observer ``est_error_at_T`` and ``final_est_error``.
    """
    t = tr.t
    norm = np.linalg.norm(tr.x, axis=1)
    end = t[-1] if tp is None else tp
    pre = t < end
    i_tp = int(np.nonzero(pre)[0][-1]) if np.any(pre) else 0
    dt_next = np.diff(np.append(t, t[-1] + (t[1] - t[0] if t.size > 1 else 0.0)))
    hold = np.clip(np.minimum(t + dt_next, end) - t, 0.0, None)
    m = {
        "norm_x_at_tp": float(norm[i_tp]),
        "t_last_sample_before_tp": float(t[i_tp]),
        "max_abs_u": float(np.max(np.abs(tr.u[pre]))) if np.any(pre) else 0.0,
        "int_u2": float(np.sum(tr.u[pre] ** 2 * hold[pre])),
        "settle_time_1e-3": _settle_time(t, norm, 1e-3),
        "final_norm_x": float(norm[-1]),
        "max_abs_u_all": float(np.max(np.abs(tr.u))),
        "finite": bool(np.all(np.isfinite(tr.x)) and np.all(np.isfinite(tr.u))),
        "samples": int(t.size),
        "tp": tp,
    }
    if tr.xhat is not None:
        err = np.linalg.norm(tr.x - tr.xhat, axis=1)
        m["final_est_error"] = float(err[-1])
        if T is not None:
            j = int(np.nonzero(t < T)[0][-1]) if np.any(t < T) else 0
            m["est_error_at_T"] = float(err[j])
            m["T"] = T
        m["finite"] = m["finite"] and bool(np.all(np.isfinite(tr.xhat)))
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in m.items()}

"""Figures of merit of a closed-loop run (written to ``metrics.json`` by ``pt-sim``)."""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from .simulate import Trajectory

__all__ = ["compute_metrics", "segment_metrics", "segment_verdicts", "SEGMENT_TOL"]

#: Default bound of ||x - r|| at a segment's reach time (pt-sim --tol, the demo).
SEGMENT_TOL = 1e-6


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
        Regulation to 0: ``norm_x_at_tp`` (||x|| at the last sample before tp),
        ``t_last_sample_before_tp``, ``max_abs_u`` and ``int_u2`` (over [0, tp)),
        ``settle_time_1e-3`` (first t after which ||x|| stays below 1e-3, None if it never
        does), ``final_norm_x``.  With a reference (``tr.ref``) the same figures of the
        error e = x - r, each segment's tp counted from its start: first ``norm_e_at_tp``
        (per segment, ||e|| at the last sample before its start + tp; None when it was cut
        short), then ``max_abs_u`` and ``int_u2`` over the whole run, ``settle_time_1e-3``
        of ||e||, ``final_norm_e``.  Always: ``max_abs_u_all``, ``finite`` (no NaN/Inf
        anywhere), ``samples``, ``tp``; with an observer ``est_error_at_T`` and
        ``final_est_error``; with a reference ``segments`` (:func:`segment_metrics`).
    """
    t = tr.t
    tracking = tr.ref is not None and tr.segment_start is not None
    dt_next = np.diff(np.append(t, t[-1] + (t[1] - t[0] if t.size > 1 else 0.0)))
    m: dict = {}
    if tracking:   # the error; each segment has its own tp: u over the whole run
        norm = np.linalg.norm(tr.x - tr.ref, axis=1)
        pre, hold = np.ones(t.size, dtype=bool), dt_next
        segments = segment_metrics(tr, tp)
        m["norm_e_at_tp"] = [seg.get("norm_e_at_reach") for seg in segments]
    else:
        norm = np.linalg.norm(tr.x, axis=1)
        end = t[-1] if tp is None else tp
        pre = t < end
        hold = np.clip(np.minimum(t + dt_next, end) - t, 0.0, None)
        i_tp = int(np.nonzero(pre)[0][-1]) if np.any(pre) else 0
        m["norm_x_at_tp"] = float(norm[i_tp])
        m["t_last_sample_before_tp"] = float(t[i_tp])
    m.update({
        "max_abs_u": float(np.max(np.abs(tr.u[pre]))) if np.any(pre) else 0.0,
        "int_u2": float(np.sum(tr.u[pre] ** 2 * hold[pre])),
        "settle_time_1e-3": _settle_time(t, norm, 1e-3),
        "final_norm_e" if tracking else "final_norm_x": float(norm[-1]),
        "max_abs_u_all": float(np.max(np.abs(tr.u))),
        "finite": bool(np.all(np.isfinite(tr.x)) and np.all(np.isfinite(tr.u))),
        "samples": int(t.size),
        "tp": tp,
    })
    if tracking:
        m["segments"] = segments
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


def segment_metrics(tr: Trajectory, tp: float | None) -> list[dict]:
    """Figures of merit of each segment of a run with a reference (:mod:`pt_core.reference`).

    Parameters
    ----------
    tr : Trajectory
        With ``ref`` and ``segment_start``.
    tp : float or None
        Prescribed time, counted from each segment's start (None: an asymptotic law).

    Returns
    -------
    list of dict
        Per segment, in order: ``start``, ``reach_time`` (start + tp), ``norm_e_at_reach``
        (||x - r|| at the last sample before the reach time, None when the next segment
        began or the run ended before it: ``cut_short``), ``t_last_sample_before_reach``,
        ``max_abs_u`` (over the segment's samples), ``samples``, ``final_norm_e`` (at its last
        sample).
    """
    norm_e = np.linalg.norm(tr.x - tr.ref, axis=1)
    starts = tr.segment_start
    out = []
    for s0 in np.unique(starts):
        idx = np.nonzero(starts == s0)[0]
        reach = None if tp is None else float(s0 + tp)
        seg = {"start": float(s0), "reach_time": reach, "samples": int(idx.size),
               "max_abs_u": float(np.max(np.abs(tr.u[idx]))),
               "final_norm_e": float(norm_e[idx[-1]])}
        if reach is not None:
            before = idx[tr.t[idx] < reach]
            nxt = int(idx[-1]) + 1  # the first sample after the segment, if any
            seg["cut_short"] = bool(tr.t[nxt] < reach if nxt < tr.t.size else tr.t[-1] < reach)
            j = int(before[-1]) if before.size else int(idx[0])
            seg["norm_e_at_reach"] = None if seg["cut_short"] else float(norm_e[j])
            seg["t_last_sample_before_reach"] = float(tr.t[j])
        out.append(seg)
    return out


def segment_verdicts(segments, tol: float = SEGMENT_TOL) -> tuple[list[str], int]:
    """One line per segment of :func:`segment_metrics` and how many missed their setpoint.

    A segment is ``reached`` when ``norm_e_at_reach < tol`` and ``MISSED`` otherwise (NaN
    too); ``cut short`` (no verdict) when the next segment began before its reach time.
    """
    lines, missed = [], 0
    for j, seg in enumerate(segments or ()):
        e = seg.get("norm_e_at_reach")
        if seg.get("reach_time") is None:
            verdict = "no tp (asymptotic law)"
        elif seg.get("cut_short"):
            verdict = "cut short (the next segment or the run's end came before the reach time)"
        elif e is not None and e < tol:
            verdict = f"reached (< {tol:g})"
        else:
            verdict = f"MISSED (not < {tol:g})"
            missed += 1
        lines.append(f"segment {j}: start {seg['start']:g} s, reach {seg.get('reach_time')} s,"
                     f" |e| = {e!r}, max |u| = {seg['max_abs_u']:.6g}: {verdict}")
    return lines, missed

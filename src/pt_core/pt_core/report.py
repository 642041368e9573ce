"""One report of a closed-loop run, whoever ran it (pt-sim, the demo's nodes, a bag).

:func:`write_report` turns a :class:`~pt_core.simulate.Trajectory` into the same three
things every time, with the same names:

* ``trajectory.csv``: ``t,x1..xn,u`` (then ``xhat1..xhatn`` with an observer), every
  value with 17 significant digits;
* ``metrics.json``: :func:`pt_core.metrics.compute_metrics` plus the caller's entries;
* the figures of :func:`pt_core.plotting.plot_run`: ``states.png``, ``control.png``,
  ``norm.png`` (and ``estimation_error.png``); with a reference they show the error.
"""

from __future__ import annotations

import json
import os
from typing import Any, Mapping, Optional

import numpy as np

from .metrics import SEGMENT_TOL, compute_metrics, segment_verdicts
from .simulate import Trajectory

__all__ = ["write_report", "write_trajectory_csv", "reach_times", "format_metrics"]


def write_trajectory_csv(path: str, tr: Trajectory) -> None:
    """``t,x1..xn,u[,xhat1..xhatn]``, one row per sample."""
    n = tr.x.shape[1]
    cols = [tr.t[:, None], tr.x, tr.u[:, None]]
    header = ["t"] + [f"x{i}" for i in range(1, n + 1)] + ["u"]
    if tr.xhat is not None:
        cols.append(tr.xhat)
        header += [f"xhat{i}" for i in range(1, n + 1)]
    np.savetxt(path, np.hstack(cols), delimiter=",", header=",".join(header), comments="",
               fmt="%.17g")


def write_report(out_dir: str, tr: Trajectory, tp: Optional[float], T: Optional[float] = None,
                 title: str = "", extra: Optional[Mapping[str, Any]] = None,
                 plots: bool = True) -> dict:
    """Write the run's report into ``out_dir`` (created) and return its metrics.

    Parameters
    ----------
    out_dir : str
    tr : Trajectory
        Sampled run (u[k] held on [t_k, t_{k+1})).
    tp, T : float or None
        Prescribed time of the law (None: asymptotic) and of the observer.
    title : str
        Title of the states figure.
    extra : mapping, optional
        Further entries for ``metrics.json`` (the run's provenance, cross-checks).
    plots : bool
        Also draw the figures.
    """
    os.makedirs(out_dir, exist_ok=True)
    metrics = compute_metrics(tr, tp, T)
    metrics.update(extra or {})
    write_trajectory_csv(os.path.join(out_dir, "trajectory.csv"), tr)
    with open(os.path.join(out_dir, "metrics.json"), "w", encoding="utf-8") as fh:
        json.dump(metrics, fh, indent=2)
    if plots:
        from .plotting import plot_run
        plot_run(out_dir, tr.t, tr.x, tr.u, tr.xhat, tp, T, title=title, ref=tr.ref,
                 reach_times=reach_times(tr.segment_start, tp))
    return metrics


def reach_times(segment_start: Optional[np.ndarray], tp: Optional[float]) -> list[float]:
    """Each segment's start + tp (none without a reference or a tp)."""
    if segment_start is None or tp is None:
        return []
    return [float(s + tp) for s in np.unique(segment_start)]


def format_metrics(metrics: Mapping[str, Any], tol: float = SEGMENT_TOL) -> tuple[str, int]:
    """The metrics table that ``pt-sim`` and the demo print, then one verdict line per
    segment (:func:`pt_core.metrics.segment_verdicts`); and how many segments missed.
    """
    rows = {k: v for k, v in metrics.items() if k != "segments"}
    width = max(len(k) for k in rows)
    lines = [f"{'metric':<{width}}  value", f"{'-' * width}  {'-' * 24}"]
    lines += [f"{key:<{width}}  {val}" for key, val in rows.items()]
    verdicts, missed = segment_verdicts(metrics.get("segments"), tol)
    return "\n".join(lines + verdicts), missed

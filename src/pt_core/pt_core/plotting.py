"""The figures of a run, whoever made it (``pt-sim``, the demo, ``pt-plot`` of a bag).

One style (:data:`PAPER_STYLE`, a single-column paper figure) and one set of names:
``states.png``, ``control.png``, ``norm.png`` and, with an observer, ``estimation_error.png``.
A run with a reference shows the error: r dashed over x1 in ``states.png``, each segment's
reach time (its start + tp) marked, and ``norm.png`` is ||x - r||.  A robot's joints:
:func:`plot_joints` (``joints.png`` of the robot demo).
"""

from __future__ import annotations

import math
import os
from typing import Mapping, Optional, Sequence

import numpy as np

__all__ = ["PAPER_STYLE", "FIGURES", "plot_run", "plot_joints"]

#: matplotlib rc settings of every figure.
PAPER_STYLE = {
    "font.family": "serif",
    "font.size": 9,
    "axes.labelsize": 9,
    "axes.titlesize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "lines.linewidth": 1.2,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linestyle": ":",
    "figure.figsize": (3.5, 2.4),
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.02,
    "mathtext.fontset": "cm",
}

#: The figures :func:`plot_run` can write (each only when it has its data).
FIGURES = ("states", "control", "norm", "estimation_error")


def _positive(values: np.ndarray) -> np.ndarray:
    """``values`` with entries <= 0 (or NaN) as NaN: gaps on a log axis, not errors."""
    values = np.asarray(values, dtype=float)
    return np.where(values > 0, values, np.nan)


def plot_run(out_dir: str, t: np.ndarray, x: np.ndarray, u: Optional[np.ndarray] = None,
             xhat: Optional[np.ndarray] = None, tp: float | None = None,
             T: float | None = None, title: str = "", t_u: np.ndarray | None = None,
             t_xhat: np.ndarray | None = None, ref: np.ndarray | None = None,
             reach_times: Sequence[float] = (), dpi: int = 200, fmt: str = "png"
             ) -> list[str]:
    """Write the figures of a run into ``out_dir`` (created); return their paths.

    Parameters
    ----------
    out_dir : str
    t, x : arrays
        Sample times (N,) and states (N, n).
    u : array, optional
        Controls, sampled at ``t_u`` (default ``t``), drawn as a staircase; no
        ``control`` figure without it.
    xhat : array, optional
        Estimates (M, n) at ``t_xhat`` (default ``t``): drawn dashed over the states, and
        ``estimation_error`` (the state interpolated at ``t_xhat``).
    tp, T : float, optional
        The law's prescribed time and the observer's, marked by vertical lines.  With a
        reference ``tp`` counts from each segment's start: ``reach_times`` are marked
        instead.
    title : str
        Title of the states figure.
    ref : (N, n) array, optional
        The reference r, r', ... at ``t``: r is drawn dashed over x1, and ``norm`` is
        ||x - ref||.
    reach_times : sequence of float
        With ``ref``: each segment's start + tp.
    dpi, fmt : int, str
        Resolution and image format (matplotlib's: png, pdf, svg, ...).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(out_dir, exist_ok=True)
    t_u = t if t_u is None else t_u
    t_xhat = t if t_xhat is None else t_xhat
    paths: list[str] = []

    def marks(ax) -> None:
        if ref is not None:
            for j, tr in enumerate(reach_times):
                ax.axvline(tr, color="0.35", ls="--", lw=0.8,
                           label="reach (start + $t_p$)" if j == 0 else None)
        elif tp is not None and math.isfinite(tp):
            ax.axvline(tp, color="0.35", ls="--", lw=0.8, label=f"$t_p$ = {tp:g} s")
        if T is not None and math.isfinite(T):
            ax.axvline(T, color="0.55", ls=":", lw=0.8, label=f"$T$ = {T:g} s")

    def save(fig, name: str) -> None:
        path = os.path.join(out_dir, f"{name}.{fmt}")
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
        paths.append(path)

    with plt.rc_context(PAPER_STYLE):
        fig, ax = plt.subplots()
        for i in range(x.shape[1]):
            ax.plot(t, x[:, i], label=f"$x_{i + 1}$")
            if xhat is not None:
                ax.plot(t_xhat, xhat[:, i], ls="--", label=f"$\\hat x_{i + 1}$")
        if ref is not None:
            ax.plot(t, ref[:, 0], color="k", ls="--", lw=1.0, label="$r$")
        marks(ax)
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel("state")
        if title:
            ax.set_title(title)
        ax.legend(loc="best", ncol=min(3, x.shape[1] + 1))
        save(fig, "states")

        if u is not None:
            fig, ax = plt.subplots()
            ax.step(t_u, u, where="post", color="C3", label="$u$")
            marks(ax)
            ax.set_xlabel("$t$ [s]")
            ax.set_ylabel("$u$")
            ax.legend(loc="best")
            save(fig, "control")

        fig, ax = plt.subplots()
        err = x - ref if ref is not None else x
        label = "$\\|x - r\\|$" if ref is not None else "$\\|x\\|$"
        ax.semilogy(t, _positive(np.linalg.norm(err, axis=1)), color="k", label=label)
        marks(ax)
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel(label)
        ax.legend(loc="best")
        save(fig, "norm")

        if xhat is not None and len(t_xhat):
            xs = np.array([np.interp(t_xhat, t, x[:, i]) for i in range(x.shape[1])]).T
            fig, ax = plt.subplots()
            ax.semilogy(t_xhat, _positive(np.linalg.norm(xs - xhat, axis=1)), color="C2",
                        label="$\\|x - \\hat x\\|$")
            marks(ax)
            ax.set_xlabel("$t$ [s]")
            ax.set_ylabel("$\\|x - \\hat x\\|$")
            ax.legend(loc="best")
            save(fig, "estimation_error")
    return paths


def plot_joints(path: str, t: np.ndarray, q: Mapping[str, np.ndarray],
                r: Mapping[str, np.ndarray], tp: Mapping[str, float], title: str = "",
                dpi: int = 200) -> str:
    """One figure of a robot's joints: each joint's position and its target (dashed, the same
    colour), its tp marked (dotted); returns ``path``.

    Parameters
    ----------
    path : str
        The file to write (its suffix gives the format).
    t : (N,) array
        Sample times.
    q, r, tp : mappings by joint name
        Position (N,), target (N,) and prescribed time of each joint.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with plt.rc_context(PAPER_STYLE):
        fig, ax = plt.subplots(figsize=(5.0, 2.8))
        for i, name in enumerate(q):
            color = f"C{i}"
            ax.plot(t, q[name], color=color, label=f"{name}: $q$")
            ax.plot(t, r[name], color=color, ls="--", lw=1.0, label=f"{name}: target")
            ax.axvline(tp[name], color=color, ls=":", lw=0.8)
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel("joint position [rad]")
        if title:
            ax.set_title(title)
        ax.legend(loc="best")
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
    return path

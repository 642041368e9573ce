"""Paper-style figures of a run (states, u, ||x|| on a log axis, estimation error)."""

from __future__ import annotations

import os
from typing import Optional

import numpy as np

__all__ = ["plot_run"]


def plot_run(out_dir: str, t: np.ndarray, x: np.ndarray, u: np.ndarray,
             xhat: Optional[np.ndarray] = None, tp: float | None = None,
             T: float | None = None, title: str = "", t_u: np.ndarray | None = None,
             t_xhat: np.ndarray | None = None) -> list[str]:
    """Write ``states.png``, ``control.png``, ``norm.png`` (and ``estimation_error.png``).

    Parameters
    ----------
    out_dir : str
        Directory for the PNG files (created).
    t, x : arrays
        Sample times (N,) and states (N, n).
    u : array
        Controls, sampled at ``t_u`` (default ``t``), drawn as a staircase.
    xhat : array, optional
        Estimates (M, n) at ``t_xhat`` (default ``t``).
    tp, T : float, optional
        Marked as dashed vertical lines.

    Returns
    -------
    list of str
        Paths written.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(out_dir, exist_ok=True)
    t_u = t if t_u is None else t_u
    t_xhat = t if t_xhat is None else t_xhat
    paths: list[str] = []

    def marks(ax) -> None:
        if tp is not None:
            ax.axvline(tp, color="k", ls="--", lw=0.8, label=f"$t_p$ = {tp:g} s")
        if T is not None:
            ax.axvline(T, color="gray", ls=":", lw=0.8, label=f"$T$ = {T:g} s")

    def save(fig, name: str) -> None:
        path = os.path.join(out_dir, name)
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        plt.close(fig)
        paths.append(path)

    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for i in range(x.shape[1]):
        ax.plot(t, x[:, i], label=f"$x_{i + 1}$")
        if xhat is not None:
            ax.plot(t_xhat, xhat[:, i], ls="--", label=f"$\\hat x_{i + 1}$")
    marks(ax)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("state")
    ax.set_title(title or "states")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, "states.png")

    fig, ax = plt.subplots(figsize=(6.4, 3.0))
    ax.step(t_u, u, where="post", color="C3", label="u")
    marks(ax)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("u")
    ax.set_title("control input")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, "control.png")

    fig, ax = plt.subplots(figsize=(6.4, 3.0))
    ax.semilogy(t, np.maximum(np.linalg.norm(x, axis=1), 1e-300), label="$\\|x\\|$")
    marks(ax)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("$\\|x\\|$")
    ax.set_title("state norm (log)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    save(fig, "norm.png")

    if xhat is not None:
        xs = np.array([np.interp(t_xhat, t, x[:, i]) for i in range(x.shape[1])]).T
        err = np.linalg.norm(xs - xhat, axis=1)
        fig, ax = plt.subplots(figsize=(6.4, 3.0))
        ax.semilogy(t_xhat, np.maximum(err, 1e-300), color="C2",
                    label="$\\|x - \\hat x\\|$")
        marks(ax)
        ax.set_xlabel("t (s)")
        ax.set_title("estimation error (log)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        save(fig, "estimation_error.png")
    return paths



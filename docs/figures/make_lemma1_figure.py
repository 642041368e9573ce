#!/usr/bin/env python3
"""Figure and numbers of docs/lemma1_tradeoff.md.

Example 1 (n = 3, k = 6, tp = 6 s) with x0 = s [-1, 0, 1] for s = 1, 10, 30, 100, once with
the paper's a = b = 1 and once with a = b = 0.03 (the Lemma 1 choice a W0 / k' ~ 1 for the
largest x0).  Continuous reference (Radau, rtol 1e-10, no guard) on [0, tp - 1e-3], plus
the 1 kHz sampled loop with the shipped guard (freeze 10 ms) for ||x(tp-)|| and max |u|.

Run from the repository root:

    tools/with_env.sh .venv python docs/figures/make_lemma1_figure.py

writes docs/figures/lemma1_tradeoff.png and prints the table of the document.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "src", "pt_core"))

from pt_core.config import ClosedLoopConfig  # noqa: E402
from pt_core.jet import chain_function  # noqa: E402
from pt_core.simulate import simulate_continuous, simulate_sampled  # noqa: E402

N, K, TP = 3, 6.0, 6.0
SCALES = (1.0, 10.0, 30.0, 100.0)
SHAPES = (1.0, 0.03)
EPS_W = 1e-4


def config(s, a, freeze):
    com = {"order": N, "system.a": [0.0] * N, "system.c": [1.0, 0.0, 0.0], "rate_hz": 1000.0}
    return ClosedLoopConfig.from_sections({
        "plant": {**com, "x0": [-s, 0.0, s], "duration": TP},
        "observer": com,
        "controller": {**com, "law": "ntv", "tp": TP, "ntv.k": K, "ntv.h_a": a, "ntv.h_b": a,
                       "guard.freeze_before": freeze}})


def W_of(t, x, a):
    z = chain_function(N, 1).scalar(1.0 / (TP - t), tuple(x), K, a, a)[0]
    return float(np.linalg.norm(z) / math.sqrt(N))


def lemma1_time(W0, a, kp, eps):
    """First t at which e^{aW} - e^{-aW} <= C1 (tp - t)^{k'} guarantees W <= eps."""
    lg0 = a * W0 + math.log(-math.expm1(-2 * a * W0))
    lge = math.log(math.exp(a * eps) - math.exp(-a * eps))
    return TP * (1.0 - math.exp((lge - lg0) / kp))


def main() -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    te = np.unique(np.concatenate([np.linspace(0.0, 0.95 * TP, 600),
                                   TP - np.logspace(math.log10(0.05 * TP), -3, 200)]))
    kp = K / N
    rows = []
    runs = {}
    for a in SHAPES:
        for s in SCALES:
            ref = simulate_continuous(config(s, a, 0.0), te[-1], t_eval=te)
            nx = np.linalg.norm(ref.x, axis=1)
            W = np.array([W_of(t, x, a) for t, x in zip(ref.t, ref.x)])
            above = np.nonzero(nx >= 1e-3)[0]
            settle = ref.t[above[-1] + 1] if above[-1] + 1 < ref.t.size else float("nan")
            below = np.nonzero(W <= EPS_W)[0]
            t_w = ref.t[below[0]] if below.size else float("nan")
            smp = simulate_sampled(config(s, a, 0.01), TP - 1e-3)
            rows.append(dict(
                a=a, s=s, W0=W[0], aW0k=a * W[0] / kp, t_pred=lemma1_time(W[0], a, kp, EPS_W),
                t_w=t_w, settle=settle,
                n99=nx[np.argmin(np.abs(ref.t - 0.99 * TP))], u0=abs(ref.u[0]),
                umax=np.max(np.abs(ref.u)), t_umax=ref.t[np.argmax(np.abs(ref.u))],
                n_tp_s=np.linalg.norm(smp.x[-1]), umax_s=np.max(np.abs(smp.u))))
            runs[(a, s)] = (ref.t, nx, np.abs(ref.u))

    print("| a = b | x0 scale | W0 | a W0 / k' | Lemma 1: W <= 1e-4 by | measured W <= 1e-4 "
          "| ||x|| < 1e-3 from | ||x(0.99 tp)|| | |u(0)| | max |u| (at t) | 1 kHz: ||x(tp-)|| "
          "| 1 kHz: max |u| |")
    print("|---" * 12 + "|")
    for r in rows:
        print(f"| {r['a']:g} | {r['s']:g} | {r['W0']:.3g} | {r['aW0k']:.3g} | "
              f"{r['t_pred']:.4f} | {r['t_w']:.4f} | {r['settle']:.3f} | {r['n99']:.2g} | "
              f"{r['u0']:.3g} | {r['umax']:.3g} ({r['t_umax']:.3f}) | {r['n_tp_s']:.2g} | "
              f"{r['umax_s']:.3g} |")

    fig, axes = plt.subplots(2, 3, figsize=(10.5, 5.8),
                             gridspec_kw={"width_ratios": [1.0, 1.0, 0.8]})
    colors = plt.cm.viridis(np.linspace(0.0, 0.85, len(SCALES)))
    for j, a in enumerate(SHAPES):
        for s, c in zip(SCALES, colors):
            t, nx, au = runs[(a, s)]
            axes[0, j].semilogy(t, np.maximum(nx, 1e-18), color=c, label=f"x0 x {s:g}")
            axes[1, j].semilogy(t, np.maximum(au, 1e-18), color=c)
        axes[0, j].set_title(f"a = b = {a:g}  (k = {K:g}, tp = {TP:g} s)", fontsize=10)
        for ax in axes[:, j]:
            ax.axvline(TP, color="k", ls="--", lw=0.8)
            ax.axvline(0.99 * TP, color="gray", ls=":", lw=0.8)
            ax.grid(True, which="major", alpha=0.3)
            ax.set_xlim(0, TP * 1.02)
        axes[0, j].set_ylim(1e-16, 1e4)
        axes[1, j].set_ylim(1e-10, 1e8)
        axes[1, j].set_xlabel("t (s)")
    axes[0, 0].set_ylabel("||x(t)||")
    axes[1, 0].set_ylabel("|u(t)|")
    axes[0, 0].legend(loc="lower left", fontsize=8)
    # summary column: how late, and how much effort, as x0 grows
    for a, mk, col in zip(SHAPES, ("o", "s"), ("tab:red", "tab:blue")):
        rs = [r for r in rows if r["a"] == a]
        sc = np.array([r["s"] for r in rs])
        meas = np.array([TP - r["t_w"] for r in rs])
        # Lemma 1 rest time in closed form (tp - t underflows relative to tp)
        pred = np.array([TP * math.exp((math.log(math.exp(a * EPS_W) - math.exp(-a * EPS_W))
                                        - a * r["W0"] - math.log(-math.expm1(-2 * a * r["W0"])))
                                       / kp) for r in rs])
        axes[0, 2].loglog(sc, meas, mk + "-", color=col, label=f"measured, a = {a:g}")
        axes[0, 2].loglog(sc, pred, mk + "--", color=col, mfc="none",
                          label=f"Lemma 1 bound, a = {a:g}")
        axes[1, 2].loglog(sc, [r["umax"] for r in rs], mk + "-", color=col,
                          label=f"max |u|, a = {a:g}")
        axes[1, 2].loglog(sc, [r["u0"] for r in rs], mk + ":", color=col, mfc="none",
                          label=f"|u(0)|, a = {a:g}")
        if np.any(np.isnan(meas)):
            axes[0, 2].annotate("a = 1, x0 x 100:\nW > 1e-4 at tp - 1 ms",
                                (sc[-1], 1e-8), fontsize=7, ha="right", color=col)
    axes[0, 2].set_title("tp - t(W <= 1e-4)", fontsize=10)
    axes[0, 2].set_ylim(1e-16, 30)
    axes[0, 2].legend(fontsize=7, loc="lower left")
    axes[1, 2].set_xlabel("x0 scale")
    axes[1, 2].legend(fontsize=7, loc="upper left")
    for ax in axes[:, 2]:
        ax.grid(True, which="major", alpha=0.3)
    fig.suptitle("Example 1, continuous reference (no guard): a bounded h (large a) delays the "
                 "convergence of large x0 towards tp (dotted: 0.99 tp; dashed: tp)", fontsize=10)
    fig.tight_layout()
    out = os.path.join(HERE, "lemma1_tradeoff.png")
    fig.savefig(out, dpi=110)
    try:  # 256-colour palette: a third of the size, visually identical for line plots
        from PIL import Image
        Image.open(out).convert("RGB").quantize(colors=256).save(out, optimize=True)
    except ImportError:
        pass
    print(f"wrote {out} ({os.path.getsize(out) / 1024:.0f} KiB)")


if __name__ == "__main__":
    main()

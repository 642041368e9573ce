"""``pt-plot``: paper-style figures of a recorded pt_control episode.

Usage::

    pt-plot BAG --out DIR [--tp TP] [--T T] [--state-topic state]
            [--control-topic control] [--estimate-topic state_estimate]
            [--dpi 300] [--format png]

Writes into ``DIR`` (each only when its topic is in the bag):

``states.png``
    ``x_i(t)`` of every state component.
``control.png``
    ``u(t)``.
``state_norm.png``
    ``||x(t)||`` on a logarithmic axis.
``estimation_error.png``
    ``||x(t) - xhat(t)||`` on a logarithmic axis (needs ``state_estimate``;
    the estimate is matched to the state by equal sample times, or
    linearly interpolated onto the state's sample times if none match).

The x axis is the sample time ``data[0]`` of the wire convention, not the
receive time. Vertical dashed lines mark the prescribed time ``tp`` and the
end time ``T`` when given, or when a status topic (``*/status``) has a
field named ``tp`` / ``t_p`` or ``T`` / ``T_end`` (its last finite value is
used). Exact zeros cannot be drawn on the log axes and leave a gap.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pt_bag.bag_io import (  # noqa: E402
    FLOAT64_MULTI_ARRAY,
    ArrayTopic,
    bag_topics,
    read_array,
    resolve_topic,
)

__all__ = ["PAPER_STYLE", "find_marks", "estimation_error", "plot_bag", "parse_args", "main"]

TP_NAMES = ("tp", "t_p")
T_NAMES = ("T", "T_end")

#: matplotlib rc settings of the figures (single-column paper figure).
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


def _last_finite(values: np.ndarray) -> float | None:
    finite = values[np.isfinite(values)]
    return float(finite[-1]) if finite.size else None


def find_marks(bag: Path | str) -> dict[str, float]:
    """Look for ``tp`` and ``T`` fields in the bag's status topics."""
    marks: dict[str, float] = {}
    for name, (msgtype, count) in sorted(bag_topics(bag).items()):
        if msgtype != FLOAT64_MULTI_ARRAY or not count or not name.endswith("status"):
            continue
        arr = read_array(bag, name)
        for key, candidates in (("tp", TP_NAMES), ("T", T_NAMES)):
            for label in candidates:
                if key not in marks and label in arr.labels:
                    value = _last_finite(arr.column(label))
                    if value is not None:
                        marks[key] = value
    return marks


def estimation_error(state: ArrayTopic, estimate: ArrayTopic) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(t, ||x - xhat||)`` on the state's sample times.

    Samples with equal times are paired; if there are fewer than two such
    pairs the estimate is interpolated onto the state times inside its
    time range.
    """
    n = min(state.data.shape[1], estimate.data.shape[1]) - 1
    if n < 1 or len(state) == 0 or len(estimate) == 0:
        return np.zeros(0), np.zeros(0)
    ks = np.round(state.t * 1e9).astype(np.int64)
    ke = np.round(estimate.t * 1e9).astype(np.int64)
    _, i_s, i_e = np.intersect1d(ks, ke, return_indices=True)
    if i_s.size >= 2:
        t = state.t[i_s]
        err = state.data[i_s, 1 : n + 1] - estimate.data[i_e, 1 : n + 1]
        return t, np.linalg.norm(err, axis=1)
    order = np.argsort(estimate.t)
    te = estimate.t[order]
    inside = (state.t >= te[0]) & (state.t <= te[-1])
    t = state.t[inside]
    xhat = np.column_stack(
        [np.interp(t, te, estimate.data[order, k]) for k in range(1, n + 1)]
    )
    return t, np.linalg.norm(state.data[inside, 1 : n + 1] - xhat, axis=1)


def _positive(values: np.ndarray) -> np.ndarray:
    """Return ``values`` with entries <= 0 replaced by NaN (gaps on log axes)."""
    return np.where(values > 0, values, np.nan)


def _marks(ax: plt.Axes, marks: dict[str, float]) -> None:
    for key, tex in (("tp", r"$t_p$"), ("T", r"$T$")):
        if key in marks and math.isfinite(marks[key]):
            ax.axvline(marks[key], color="0.35", linestyle="--", linewidth=0.9)
            ax.annotate(tex, xy=(marks[key], 1.0), xycoords=("data", "axes fraction"),
                        xytext=(2, -10), textcoords="offset points", fontsize=8, color="0.25")


def _save(fig: plt.Figure, path: Path, dpi: int) -> Path:
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def plot_bag(
    bag: Path | str,
    out_dir: Path | str,
    tp: float | None = None,
    T: float | None = None,
    state_topic: str = "state",
    control_topic: str = "control",
    estimate_topic: str = "state_estimate",
    dpi: int = 300,
    fmt: str = "png",
) -> list[Path]:
    """Draw the figures of one bag; return the written files."""
    bag = Path(bag)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    topics = bag_topics(bag)
    marks = find_marks(bag)
    if tp is not None:
        marks["tp"] = tp
    if T is not None:
        marks["T"] = T

    def load(name: str) -> ArrayTopic | None:
        resolved = resolve_topic(topics, name)
        if resolved is None or topics[resolved][0] != FLOAT64_MULTI_ARRAY:
            return None
        arr = read_array(bag, resolved)
        return arr if len(arr) else None

    state, control, estimate = load(state_topic), load(control_topic), load(estimate_topic)
    written: list[Path] = []
    with plt.rc_context(PAPER_STYLE):
        if state is not None:
            fig, ax = plt.subplots()
            for k, label in enumerate(state.labels[1:], start=1):
                ax.plot(state.t, state.data[:, k], label=rf"${label[0]}_{{{label[1:]}}}$"
                        if len(label) > 1 and label[1:].isdigit() else label)
            _marks(ax, marks)
            ax.set_xlabel(r"$t$ [s]")
            ax.set_ylabel(r"$x_i(t)$")
            ax.legend(loc="best", ncol=min(3, max(1, len(state.labels) - 1)))
            written.append(_save(fig, out / f"states.{fmt}", dpi))

            fig, ax = plt.subplots()
            norm = np.linalg.norm(np.nan_to_num(state.data[:, 1:]), axis=1)
            ax.semilogy(state.t, _positive(norm), color="k")
            _marks(ax, marks)
            ax.set_xlabel(r"$t$ [s]")
            ax.set_ylabel(r"$\|x(t)\|$")
            written.append(_save(fig, out / f"state_norm.{fmt}", dpi))
        if control is not None:
            fig, ax = plt.subplots()
            for k, label in enumerate(control.labels[1:], start=1):
                ax.plot(control.t, control.data[:, k], label=label)
            _marks(ax, marks)
            ax.set_xlabel(r"$t$ [s]")
            ax.set_ylabel(r"$u(t)$")
            if control.data.shape[1] > 2:
                ax.legend(loc="best")
            written.append(_save(fig, out / f"control.{fmt}", dpi))
        if state is not None and estimate is not None:
            t, err = estimation_error(state, estimate)
            if t.size:
                fig, ax = plt.subplots()
                ax.semilogy(t, _positive(err), color="k")
                _marks(ax, marks)
                ax.set_xlabel(r"$t$ [s]")
                ax.set_ylabel(r"$\|x(t)-\hat{x}(t)\|$")
                written.append(_save(fig, out / f"estimation_error.{fmt}", dpi))
    return written


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """Parse the command line."""
    p = argparse.ArgumentParser(prog="pt-plot", description="Plot a recorded episode.")
    p.add_argument("bag", help="bag directory")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--tp", type=float, default=None, help="prescribed time (dashed line)")
    p.add_argument("--T", type=float, default=None, dest="T", help="end time (dashed line)")
    p.add_argument("--state-topic", default="state")
    p.add_argument("--control-topic", default="control")
    p.add_argument("--estimate-topic", default="state_estimate")
    p.add_argument("--dpi", type=int, default=300)
    p.add_argument("--format", default="png", dest="fmt", help="image format (default png)")
    return p.parse_args(list(argv))


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``pt-plot``; return the exit code."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        files = plot_bag(args.bag, args.out, args.tp, args.T, args.state_topic,
                         args.control_topic, args.estimate_topic, args.dpi, args.fmt)
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # noqa: BLE001 - unreadable bag, bad format ...
        print(f"pt-plot: error: {exc}", file=sys.stderr)
        return 1
    if not files:
        print(f"pt-plot: error: nothing to plot in {args.bag}", file=sys.stderr)
        return 1
    for path in files:
        print(f"pt-plot: wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``pt-plot``: the figures of a recorded pt_control episode.

Usage::

    pt-plot BAG --out DIR [--params-file FILE] [--tp TP] [--T T]
            [--state-topic state] [--control-topic control]
            [--estimate-topic state_estimate] [--dpi 300] [--format png]

Writes into ``DIR`` the figures of :func:`pt_core.plotting.plot_run`, the same style and
names as ``pt-sim`` and the demo (each only when its topic is in the bag): ``states.png``,
``control.png`` (needs the control topic), ``norm.png`` (||x|| on a logarithmic axis) and
``estimation_error.png`` (needs ``state_estimate``; the state is interpolated at the
estimate's sample times).  Each sample time counts once (the first copy of a re-sent one).

With ``--params-file`` (the file the run used) the marks are its ``tp`` and ``T`` and a run
with a reference shows the error: r dashed over x1, each segment's reach time (its start
+ tp) marked, ``norm.png`` of ||x - r||.  A setpoint set at run time is not in the file.
``--tp`` / ``--T`` win; without either, a status topic (``*/status``) with a field named
``tp`` / ``t_p`` or ``T`` / ``T_end`` gives them (its last finite value).

The x axis is the sample time ``data[0]`` of the wire convention, not the receive time.
Exact zeros cannot be drawn on the log axes and leave a gap.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from pt_bag.bag_io import FLOAT64_MULTI_ARRAY, bag_topics, read_array, resolve_topic

__all__ = ["find_marks", "plot_bag", "parse_args", "main"]

TP_NAMES = ("tp", "t_p")
T_NAMES = ("T", "T_end")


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
    params_file: str | None = None,
) -> list[Path]:
    """Draw the figures of one bag (see the module); return the written files."""
    from pt_core.plotting import plot_run
    from pt_core.reference import reference_along
    from pt_core.report import reach_times

    bag = Path(bag)
    topics = bag_topics(bag)

    def load(name: str):
        resolved = resolve_topic(topics, name)
        if resolved is None or topics[resolved][0] != FLOAT64_MULTI_ARRAY:
            return None, None
        arr = read_array(bag, resolved)
        return arr.unique() if len(arr) else (None, None)

    t, x = load(state_topic)
    if t is None:
        return []
    t_u, u = load(control_topic)
    t_e, xhat = load(estimate_topic)
    n = min(x.shape[1], xhat.shape[1]) if xhat is not None else x.shape[1]
    marks = find_marks(bag)
    ref = seg_start = None
    if params_file is not None:
        from pt_core.config import ClosedLoopConfig
        cfg = ClosedLoopConfig.from_file(params_file)
        marks.update({k: v for k, v in (("tp", cfg.tp), ("T", cfg.T)) if v is not None})
        ref, seg_start = reference_along(cfg.controller, t)
    marks.update({k: v for k, v in (("tp", tp), ("T", T)) if v is not None})
    paths = plot_run(str(out_dir), t, x[:, :n], None if u is None else u[:, 0],
                     None if xhat is None else xhat[:, :n], marks.get("tp"), marks.get("T"),
                     t_u=t_u, t_xhat=t_e, ref=None if ref is None else ref[:, :n],
                     reach_times=reach_times(seg_start, marks.get("tp")), dpi=dpi, fmt=fmt)
    return [Path(p) for p in paths]


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """Parse the command line."""
    p = argparse.ArgumentParser(prog="pt-plot", description="Plot a recorded episode.")
    p.add_argument("bag", help="bag directory")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--params-file", default=None, metavar="FILE",
                   help="the run's parameter file: tp, T and the reference from it")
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
                         args.control_topic, args.estimate_topic, args.dpi, args.fmt,
                         args.params_file)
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

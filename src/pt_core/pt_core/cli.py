"""``pt-sim``: run a parameter file's closed loop offline and write its results.

::

    pt-sim --params-file src/pt_bringup/config/example1_ntv.yaml --out runs/ex1

writes ``trajectory.csv`` (``t,x1..xn,u`` then ``xhat1..xhatn`` with an
observer), ``metrics.json`` and the PNG figures of :mod:`pt_core.plotting`.
``--mode continuous`` runs the ``solve_ivp`` reference instead of the
sampled-data loop.  Exit status: 0 on success, 2 for an invalid parameter file
(the reason on stderr), 1 when the run itself fails (e.g. the continuous solver
gives up on a discontinuous law).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Sequence

import numpy as np

from .config import ClosedLoopConfig
from .metrics import compute_metrics
from .simulate import simulate_continuous, simulate_sampled

__all__ = ["main", "run"]


def run(params_file: str, out: str, mode: str = "sampled", duration: float | None = None,
        plots: bool = True) -> dict:
    """Simulate ``params_file`` and write the results into ``out``; return the metrics."""
    cfg = ClosedLoopConfig.from_file(params_file)
    if mode == "sampled":
        tr = simulate_sampled(cfg, duration)
    else:
        tr = simulate_continuous(cfg, duration or cfg.plant["duration"])
    ctrl = cfg.controller
    tp = None if (ctrl["law"] == "linear" or (ctrl["law"] == "ntv" and ctrl["ntv.r"] == 0)) \
        else ctrl["tp"]
    T = cfg.observer["T"] if cfg.uses_observer else None
    metrics = compute_metrics(tr, tp, T)
    metrics.update({"params_file": os.path.abspath(params_file), "mode": mode,
                    "law": ctrl["law"], "feedback": ctrl["feedback"],
                    "rate_hz": cfg.plant["rate_hz"]})
    os.makedirs(out, exist_ok=True)
    n = tr.x.shape[1]
    cols = [tr.t[:, None], tr.x, tr.u[:, None]]
    header = ["t"] + [f"x{i}" for i in range(1, n + 1)] + ["u"]
    if tr.xhat is not None:
        cols.append(tr.xhat)
        header += [f"xhat{i}" for i in range(1, n + 1)]
    np.savetxt(os.path.join(out, "trajectory.csv"), np.hstack(cols), delimiter=",",
               header=",".join(header), comments="", fmt="%.17g")
    with open(os.path.join(out, "metrics.json"), "w", encoding="utf-8") as fh:
        json.dump(metrics, fh, indent=2)
    if plots:
        from .plotting import plot_run
        plot_run(out, tr.t, tr.x, tr.u, tr.xhat, tp, T, title=os.path.basename(params_file))
    return metrics


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``pt-sim``."""
    ap = argparse.ArgumentParser(prog="pt-sim", description=__doc__.split("\n\n")[0])
    ap.add_argument("--params-file", required=True, help="ROS 2 parameter YAML file")
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--mode", choices=("sampled", "continuous"), default="sampled")
    ap.add_argument("--duration", type=float, default=None, help="override plant duration (s)")
    ap.add_argument("--no-plots", action="store_true")
    args = ap.parse_args(argv)
    try:
        metrics = run(args.params_file, args.out, args.mode, args.duration, not args.no_plots)
    except (ValueError, OSError) as exc:
        print(f"pt-sim: error: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:  # e.g. the continuous reference's solver gave up
        print(f"pt-sim: run failed: {exc}", file=sys.stderr)
        return 1
    width = max(len(k) for k in metrics)
    for key, val in metrics.items():
        print(f"{key:<{width}}  {val}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

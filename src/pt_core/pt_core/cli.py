"""``pt-sim``: run a parameter file's closed loop offline and write its results.

::

    pt-sim --params-file src/pt_bringup/config/example1_ntv.yaml --out runs/ex1

writes ``trajectory.csv`` (``t,x1..xn,u`` then ``xhat1..xhatn`` with an
observer), ``metrics.json`` and the PNG figures of :mod:`pt_core.plotting`.
``--mode continuous`` runs the ``solve_ivp`` reference instead of the
sampled-data loop.  With a reference (``reference.*``, :mod:`pt_core.reference`)
it prints one verdict per segment: ``reached`` when ||x - r|| at the last sample
before the segment's start + tp is below ``--tol`` (default 1e-6), ``MISSED``
otherwise, ``cut short`` when the next segment began before it.  Exit status: 0 on
success, 2 for an invalid parameter file (the reason on stderr), 1 when the run
itself fails (e.g. the continuous solver gives up on a discontinuous law) or a
segment missed its setpoint.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Sequence

from .config import ClosedLoopConfig
from .report import format_metrics, write_report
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
    extra = {"params_file": os.path.abspath(params_file), "mode": mode, "law": ctrl["law"],
             "feedback": ctrl["feedback"], "rate_hz": cfg.plant["rate_hz"]}
    return write_report(out, tr, cfg.tp, cfg.T, title=os.path.basename(params_file),
                        extra=extra, plots=plots)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``pt-sim``."""
    ap = argparse.ArgumentParser(prog="pt-sim", description=__doc__.split("\n\n")[0])
    ap.add_argument("--params-file", required=True, help="ROS 2 parameter YAML file")
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--mode", choices=("sampled", "continuous"), default="sampled")
    ap.add_argument("--duration", type=float, default=None, help="override plant duration (s)")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--tol", type=float, default=1e-6,
                    help="verdict of each reference segment: ||x - r|| at its reach time "
                         "below this (default 1e-6)")
    args = ap.parse_args(argv)
    try:
        metrics = run(args.params_file, args.out, args.mode, args.duration, not args.no_plots)
    except (ValueError, OSError) as exc:
        print(f"pt-sim: error: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:  # e.g. the continuous reference's solver gave up
        print(f"pt-sim: run failed: {exc}", file=sys.stderr)
        return 1
    table, missed = format_metrics(metrics, args.tol)
    print(table)
    if missed:
        print(f"pt-sim: {missed} segment(s) missed the setpoint at the reach time",
              file=sys.stderr)
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())

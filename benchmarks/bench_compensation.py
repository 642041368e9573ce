"""Latency compensation with injected timing: what hurt, and what the defaults do.

    tools/with_env.sh .venv python benchmarks/bench_compensation.py [--seeds 8] [--json]

Runs pt_core.realtime_sim (the nodes' real-time loop, event by event, with the nodes'
ControlPlanner, LatencyCompensator, HeldControl and AppliedControls; no ROS, no wall clock)
on Example 1 (state feedback) and Example 2 (output feedback, in real time from 3.5 s, the
lockstep state before) at 1 kHz, for each timing profile and seed, in these variants:

``none``
    no compensation, the plant reporting its control (the reference of every ratio);
``none_by_stamp``
    no compensation, no report: the observer takes the control stamped a period before
    each interval (what it did before the report);
``model_no_report``
    compensation without the report: the delay estimated from the input arrivals, the
    first period's control from the controls sent, the horizon following every estimate
    (``latency.settle`` 1), the observer by the stamps (the compensation before the report);
``model_settle1``
    with the report, the horizon following every measured delay;
``model``
    with the report, ``latency.settle`` 20;
``model_periods2``
    with the report, a fixed horizon of 2 periods (too long where the loop takes one);
``plan`` (the default)
    the controller sends plans of ``latency.plan_steps`` (20) controls, the plant applies
    each sample's entry.

Prints, per example, profile and variant, the median, min and max of ||x|| at the last
sample before tp and of its ratio to ``none`` (same seed), and on how many seeds it is
worse than ``none``.  Deterministic: the same seeds give the same figures.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROFILES = {
    # the loop within a period: deliveries 0.1-0.3 ms
    "quiet": {},
    # deliveries and callbacks several times longer, 5 % of them 2 ms later, ten 3 ms
    # machine stalls a second: the loop takes one to several periods
    "loaded": dict(hop=(3e-4, 3e-4), compute=(1e-4, 2e-4), p_slow=0.05, slow=2e-3,
                   stall_rate=10.0, stall_mean=3e-3),
    # the loaded profile three times worse: twenty 5 ms stalls a second
    "heavy": dict(hop=(3e-4, 1e-3), compute=(1e-4, 5e-4), p_slow=0.1, slow=3e-3,
                  stall_rate=20.0, stall_mean=5e-3),
}

VARIANTS = {
    "none": dict(compensation="none"),
    "none_by_stamp": dict(compensation="none", report=False),
    "model_no_report": dict(compensation="model", report=False, settle=1),
    "model_settle1": dict(compensation="model", settle=1),
    "model": dict(compensation="model"),
    "model_periods2": dict(compensation="model", periods=2),
    "plan": dict(compensation="plan"),
    "auto": {},
}

EXAMPLES = {"example1_ntv": 0.0, "example2_output_feedback": 3.5}   # real time from
TP, DURATION = 6.0, 6.05


def _stats(vals: list[float]) -> dict:
    return {"median": statistics.median(vals), "min": min(vals), "max": max(vals)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--profile", action="append", choices=sorted(PROFILES))
    ap.add_argument("--variant", action="append", choices=list(VARIANTS),
                    help="only these (none, the reference, always)")
    a = ap.parse_args(argv)
    from pt_core.config import ClosedLoopConfig
    from pt_core.realtime_sim import RealtimeTiming, simulate_realtime
    out: dict = {"date": time.strftime("%Y-%m-%d %H:%M"), "seeds": a.seeds}
    for example, start in EXAMPLES.items():
        cfg = ClosedLoopConfig.from_file(str(ROOT / "src/pt_bringup/config" / f"{example}.yaml"))
        for profile in a.profile or PROFILES:
            variants = {v: kw for v, kw in VARIANTS.items()
                        if not a.variant or v == "none" or v in a.variant}
            norms = {v: [] for v in variants}
            for seed in range(a.seeds):
                timing = RealtimeTiming(seed=seed, **PROFILES[profile])
                for v, kw in variants.items():
                    run = simulate_realtime(cfg, timing, DURATION, start=start, **kw)
                    norms[v].append(run.norm_before(TP))
            ref = norms["none"]
            res = {}
            for v, vals in norms.items():
                ratios = [x / r for x, r in zip(vals, ref)]
                res[v] = {"norm_x_at_tp": _stats(vals), "ratio_to_none": _stats(ratios),
                          "worse_than_none": sum(x > r for x, r in zip(vals, ref))}
            out[f"{example} {profile}"] = res
            if not a.json:
                print(f"{example}, {profile} timing ({a.seeds} seeds): "
                      "||x(tp-)|| median [min, max], ratio to none median [min, max], worse")
                for v, r in res.items():
                    n, q = r["norm_x_at_tp"], r["ratio_to_none"]
                    print(f"  {v:16s} {n['median']:.2g} [{n['min']:.2g}, {n['max']:.2g}]   "
                          f"{q['median']:.2g} [{q['min']:.2g}, {q['max']:.2g}]   "
                          f"{r['worse_than_none']}")
    if a.json:
        print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Memory soak: node RSS during a long real-time run at 1 kHz, with a recorder writing.

    tools/with_env.sh .venv python benchmarks/bench_soak.py --minutes 10 [--json]
    make soak                                   # the same, 10 minutes

Example 1 runs in real time (plant and controller on their own 1 kHz timers,
``duration: 0`` = endless) while ``record_node`` writes ``state`` and
``control`` into an mcap bag, and a bare rclpy node idles beside them as the
reference, all started in the same run.  The resident memory (VmRSS) of every
process is sampled every few seconds.  Reported per process: RSS after
start-up (the first sample after a 20 s warm-up), at the end, the growth
between them, the least-squares slope over the whole run in MB per 10
minutes, and the ratio to the bare node.  Also: whether the bag holds every
state sample k = 0..last (a gap in the sample times is a lost message).
Targets (issue 6): each node at most 1.5x the bare node, growth under 5 MB in
10 minutes, the recorder flat while it writes.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pt_ros_common.services import ready_and_settled
from pt_ros_common.testing import derived_params, executable

from _ros_world import CONFIG, World, plant_diagnostics, report, rss_mb

WARMUP_S = 20.0
BARE_NODE = ("import rclpy, time; rclpy.init(); n = rclpy.create_node('bare'); "
             "print('ready', flush=True); time.sleep(1e6)")


def soak(seconds: float, rate: float = 1000.0, every: float = 5.0) -> dict:
    from std_srvs.srv import Trigger
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        w = World(tmp)
        try:
            params = derived_params(CONFIG / "example1_ntv.yaml", tmp / "p.yaml",
                                    **{"/**": {"lockstep": False, "rate_hz": rate}},
                                    plant={"duration": 0.0, "autostart": False})
            ros = ["--ros-args", "--params-file", str(params)]
            procs = {"controller": w.start(
                         [executable("pt_controller", "controller_node"), *ros], "c"),
                     "plant": w.start([executable("pt_plant_sim", "plant_node"), *ros], "p"),
                     "recorder": w.start([executable("pt_bag", "record_node"), "--out",
                                          str(tmp / "bag"), "--topics", "state", "control"],
                                         "rec"),
                     "bare": w.start([sys.executable, "-c", BARE_NODE], "bare")}
            diag = plant_diagnostics(w)
            cli = w.node.create_client(Trigger, "/plant/reset")
            w.spin_for(35.0, ready_and_settled(cli))
            w.spin_for(2.0)   # let the recorder discover the topics
            fut = cli.call_async(Trigger.Request())
            w.spin_for(30.0, fut.done)
            t0 = time.monotonic()
            series: dict[str, list] = {n: [] for n in procs}
            times: list[float] = []
            while time.monotonic() - t0 < WARMUP_S + seconds:
                w.spin_for(every)
                times.append(time.monotonic() - t0)
                for n, p in procs.items():
                    series[n].append(rss_mb(p.pid))
            k_end = int(diag[-1][1]["k"]) if diag else None
            for n in ("plant", "controller"):   # stop the producers, then the recorder drains
                os.killpg(procs[n].pid, signal.SIGINT)
                procs[n].wait(30)
            os.killpg(procs["recorder"].pid, signal.SIGINT)
            procs["recorder"].wait(120)
            from pt_bag.bag_io import bag_topics, read_array
            recorded = {k.lstrip("/"): v[1] for k, v in bag_topics(tmp / "bag").items()}
            ks = np.unique(np.round(read_array(tmp / "bag", "state").t * rate).astype(np.int64))
            out: dict = {"seconds": seconds, "rate_hz": rate, "samples_at_last_report": k_end,
                         "rss_series_s": [round(v, 2) for v in times],
                         "recorded": recorded, "bag_mb": sum(
                             f.stat().st_size for f in (tmp / "bag").iterdir()) / 2**20,
                         # every state sample k = 0..last must be in the bag: a gap is a loss
                         "state_first_k": int(ks[0]), "state_last_k": int(ks[-1]),
                         "state_samples_lost": int(ks[-1] - ks[0] + 1 - ks.size)}
            t = np.asarray(times)
            after = t >= WARMUP_S
            bare = series["bare"]
            for n, rss in series.items():
                r = np.asarray(rss)
                slope = np.polyfit(t[after], r[after], 1)[0] if after.sum() > 2 else float("nan")
                out[n] = {"rss_series_mb": [round(float(v), 3) for v in r],
                          "rss_start_mb": float(r[after][0]), "rss_end_mb": float(r[-1]),
                          "rss_max_mb": float(r.max()),
                          "growth_mb": float(r[-1] - r[after][0]),
                          "slope_mb_per_10min": float(slope * 600.0),
                          "ratio_to_bare_end": float(r[-1] / bare[-1])}
            return out
        finally:
            w.close()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--every", type=float, default=5.0, help="seconds between RSS samples")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    out = {"date": time.strftime("%Y-%m-%d %H:%M"), "load_avg_start": os.getloadavg()[0]}
    out.update(soak(a.minutes * 60.0, every=a.every))
    out["load_avg_end"] = os.getloadavg()[0]
    report(out, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())

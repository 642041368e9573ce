"""Closed loop over DDS: lockstep steps per second against a bare rclpy ping-pong.

    tools/with_env.sh .venv python benchmarks/bench_loop.py [--seconds 8] [--json]

Measured in one run, as ratios: a ping-pong of the same message between two
processes (the middleware's limit here), the state-feedback lockstep loop
(plant -> controller -> plant, Example 1) and the output-feedback loop (plant
-> observer -> controller -> plant, Example 2), each with the
SingleThreadedExecutor and the EventsExecutor (the nodes' ``executor``
parameter), reliable QoS.  Also: real-time
mode at 500 Hz and 1 kHz (plant timer jitter, missed periods and loop
latency from its /diagnostics, CPU per node), with the default scheduling and
with ``sched_priority: 50``, each against a bare rclpy timer in the same run;
record_node throughput (two topics at 1-4 kHz each, messages lost), resident
memory of each node process against a bare rclpy node, and (full run only) a
2-minute memory soak (bench_soak.py; ``make soak`` runs 10 minutes).  Needs
the workspace built (make build).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _ros_world import (ROOT, World, cpu_s, exe, lockstep_rate, own_domain_env,
                        plant_diagnostics, report, rss_mb, write_params)
from bench_soak import soak


def pingpong(seconds: float, executor: str, reliability: str = "reliable") -> dict:
    with tempfile.TemporaryDirectory() as d:
        w = World(Path(d))
        try:
            qos = ["--executor", executor, "--reliability", reliability]
            w.start([sys.executable, str(ROOT / "benchmarks/_pingpong.py"), "pong", *qos], "pong")
            out = subprocess.run([sys.executable, str(ROOT / "benchmarks/_pingpong.py"), "ping",
                                  "--seconds", str(seconds), *qos],
                                 env=w.env, capture_output=True, text=True, timeout=seconds + 60)
            return json.loads(out.stdout.strip().splitlines()[-1])
        finally:
            w.close()


def lockstep(example: str, observer: bool, seconds: float, executor: str,
             reliability: str = "reliable", composed: bool = False) -> dict:
    """Steps per second of the lockstep loop, from the plant's own /diagnostics (k and the
    stamp of two reports), so that no extra subscriber loads the loop.  ``composed``: all
    nodes in one process (``pt_composed``).
    """
    from std_srvs.srv import Trigger
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        w = World(tmp)
        try:
            params = write_params(example, tmp, "p.yaml",
                             {"executor": executor, "qos.reliability": reliability},
                             {"duration": 1e6, "autostart": False})
            ros = ["--ros-args", "--params-file", str(params)]
            if composed:
                nodes = {"composed": w.start([exe("pt_bringup", "pt_composed"), *ros], "all")}
            else:
                nodes = {"controller": w.start([exe("pt_controller", "controller_node"), *ros],
                                               "c")}
                if observer:
                    nodes["observer"] = w.start([exe("pt_observer", "observer_node"), *ros], "o")
                nodes["plant"] = w.start([exe("pt_plant_sim", "plant_node"), *ros], "p")
            diag = plant_diagnostics(w)
            cli = w.node.create_client(Trigger, "/plant/reset")
            w.spin_for(30.0, cli.service_is_ready)
            w.spin_for(1.0)
            fut = cli.call_async(Trigger.Request())
            w.spin_for(30.0, fut.done)
            w.spin_for(2.0)  # warm-up
            res = lockstep_rate(w, diag, nodes, seconds)
            res.update({f"rss_mb_{n}": rss_mb(p.pid) for n, p in nodes.items()})
            return res
        finally:
            w.close()


def realtime(rate: float, seconds: float, priority: int = 0) -> dict:
    """Example 1 in real time: the plant's timer jitter, missed periods and loop latency
    (sample published -> first control computed from it received) from its /diagnostics,
    and CPU per node.  ``priority`` > 0 runs the nodes with ``sched_priority`` (SCHED_FIFO).
    """
    from std_srvs.srv import Trigger
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        w = World(tmp)
        try:
            params = write_params("example1_ntv.yaml", tmp, "p.yaml",
                             {"lockstep": False, "rate_hz": rate, "sched_priority": priority},
                             {"duration": 0.0, "autostart": False})
            ros = ["--ros-args", "--params-file", str(params)]
            nodes = {"controller": w.start([exe("pt_controller", "controller_node"), *ros], "c"),
                     "plant": w.start([exe("pt_plant_sim", "plant_node"), *ros], "p")}
            diag = plant_diagnostics(w)
            cli = w.node.create_client(Trigger, "/plant/reset")
            w.spin_for(30.0, cli.service_is_ready)
            w.spin_for(1.0)
            cpu0 = {n: cpu_s(p.pid) for n, p in nodes.items()}
            fut = cli.call_async(Trigger.Request())
            w.spin_for(30.0, fut.done)
            t0 = time.monotonic()
            w.spin_for(seconds + 1.5)
            el = time.monotonic() - t0
            last = diag[-1][1] if diag else {}
            res = {k.removeprefix("timer."): float(v) for k, v in last.items()
                   if k.startswith(("timer.", "latency."))}
            res.update({f"cpu_{n}": (cpu_s(p.pid) - cpu0[n]) / el for n, p in nodes.items()})
            if res.get("ticks"):
                res["missed_fraction"] = res["missed_periods"] / res["ticks"]
            return res
        finally:
            w.close()


def recorder(rate: float, seconds: float) -> dict:
    """record_node against a publisher of two topics at ``rate`` samples/s each."""
    count = int(rate * seconds)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        w = World(tmp)
        try:
            bag = tmp / "bag"
            rec = w.start([exe("pt_bag", "record_node"), "--out", str(bag),
                           "--topics", "state", "control"], "rec")
            rss0 = None
            time.sleep(1.0)
            pub = subprocess.run(
                [sys.executable, str(ROOT / "src/pt_bag/test/_publisher.py"),
                 "--topic", "state:3", "--topic", "control:1", "--rate", str(rate),
                 "--count", str(count), "--wait-subs", "1"],
                env=w.env, capture_output=True, text=True, timeout=seconds * 4 + 60)
            rss0 = rss_mb(rec.pid)
            time.sleep(1.0)
            os.killpg(rec.pid, signal.SIGINT)
            rec.wait(30)
            sys.path.insert(0, str(ROOT / "src" / "pt_bag"))
            from pt_bag.bag_io import bag_topics
            got = {k.lstrip("/"): v[1] for k, v in bag_topics(bag).items()}
            sent = json.loads(pub.stdout.strip().splitlines()[-1]).get("sent", {})
            return {"rate_per_topic": rate, "sent": sent, "recorded": got,
                    "lost": sum(int(v) for v in sent.values()) - sum(got.values()),
                    "recorder_rss_mb_end": rss0}
        finally:
            w.close()


def bare_timer(rate: float, seconds: float, priority: int = 0) -> dict:
    """The same timer statistics for a bare rclpy node whose timer does nothing."""
    cmd = [sys.executable, str(ROOT / "benchmarks/_bare_timer.py"), "--rate", str(rate),
           "--seconds", str(seconds), "--priority", str(priority)]
    res, env = own_domain_env()
    with res:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=seconds + 60,
                             check=True, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def bare_node_rss() -> float:
    code = ("import rclpy, time; rclpy.init(); n = rclpy.create_node('bare'); "
            "import sys; print('ready', flush=True); time.sleep(30)")
    res, env = own_domain_env()
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                         start_new_session=True, env=env)
    try:
        p.stdout.readline()
        time.sleep(1.0)
        return rss_mb(p.pid)
    finally:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait()
        res.release()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=8.0, help="measurement window per case")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true", help="3 s windows, fewer cases, no soak")
    a = ap.parse_args(argv)
    sec = 3.0 if a.quick else a.seconds
    out: dict = {"date": time.strftime("%Y-%m-%d %H:%M"), "load_avg": os.getloadavg()[0]}
    execs = ["events", "single_threaded"]
    for ex in execs:
        out[f"pingpong_{ex}"] = pingpong(sec, ex)
    best = max(out[f"pingpong_{ex}"]["round_trips_per_s"] for ex in execs)
    for ex in execs:
        same = out[f"pingpong_{ex}"]["round_trips_per_s"]
        for name, cfg, obs in (("ex1", "example1_ntv.yaml", False),
                               ("ex2", "example2_output_feedback.yaml", True)):
            r = lockstep(cfg, obs, sec, ex)
            r["ratio_to_pingpong_same_executor"] = r["steps_per_s"] / same
            r["ratio_to_fastest_pingpong"] = r["steps_per_s"] / best
            out[f"lockstep_{name}_{ex}"] = r
    # QoS: best-effort data topics, the fastest executor (a lost sample in lockstep waits
    # for the plant's lockstep_timeout re-publish)
    pp_be = pingpong(sec, "events", "best_effort")
    out["pingpong_events_best_effort"] = pp_be
    r = lockstep("example1_ntv.yaml", False, sec, "events", "best_effort")
    r["ratio_to_pingpong_same_qos"] = r["steps_per_s"] / pp_be["round_trips_per_s"]
    out["lockstep_ex1_events_best_effort"] = r
    # all nodes in one process (pt_composed), against the two-process ping-pong above
    r = lockstep("example1_ntv.yaml", False, sec, "events", composed=True)
    r["ratio_to_pingpong_same_executor"] = r["steps_per_s"] / out["pingpong_events"][
        "round_trips_per_s"]
    out["lockstep_ex1_events_composed"] = r
    rt_sec = sec if a.quick else max(sec, 30.0)
    for rate in ([1000.0] if a.quick else [500.0, 1000.0]):
        out[f"realtime_{int(rate)}hz"] = realtime(rate, rt_sec)
        out[f"bare_timer_{int(rate)}hz"] = bare_timer(rate, rt_sec)
    out["realtime_1000hz_fifo50"] = realtime(1000.0, rt_sec, priority=50)
    out["bare_timer_1000hz_fifo50"] = bare_timer(1000.0, rt_sec, priority=50)
    for rate in ([1000.0] if a.quick else [1000.0, 2000.0, 4000.0]):
        out[f"recorder_{int(rate)}hz_x2_topics"] = recorder(rate, 2.0 if a.quick else 5.0)
    out["bare_rclpy_node_rss_mb"] = bare_node_rss()
    if not a.quick:
        out["soak_120s"] = soak(120.0)
    report(out, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())

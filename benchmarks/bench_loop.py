"""Closed loop over DDS: lockstep steps per second against a bare rclpy ping-pong.

    tools/with_env.sh .venv python benchmarks/bench_loop.py [--seconds 8] [--json]

Measured in one run, as ratios: a ping-pong of the same message between two
processes (the middleware's limit here), the state-feedback lockstep loop
(plant -> controller -> plant, Example 1) and the output-feedback loop (plant
-> observer -> controller -> plant, Example 2), each with the
SingleThreadedExecutor and the EventsExecutor (the nodes' ``executor``
parameter), reliable QoS; all nodes in one process (``pt_composed``) against the
ping-pong, in rounds (the median of the paired ratios).  Also: real-time
mode at 500 Hz and 1 kHz (plant timer jitter, missed periods and loop
latency from its /diagnostics, CPU per node), with the default scheduling and
with ``sched_priority: 50``, each against a bare rclpy timer running at the same time
(the same load), in rounds (median, min, max; the row's ratio is the median of the
paired ratios); the alternatives of the plant's clock (bare timers on a thread of their
own: ``clock_nanosleep`` to absolute deadlines, a relative sleep, an Event wait) beside
the bare rclpy timer, all four at the same time;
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
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pt_ros_common.services import ready_and_settled
from pt_ros_common.testing import derived_params, executable

from _ros_world import (CONFIG, ROOT, World, cpu_s, lockstep_rate, own_domain_env,
                        plant_diagnostics, report, rss_mb)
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
            common = {"executor": executor, "qos.reliability": reliability}
            params = derived_params(CONFIG / example, tmp / "p.yaml", **{"/**": common},
                                    plant={"duration": 1e6, "autostart": False})
            ros = ["--ros-args", "--params-file", str(params)]
            if composed:
                nodes = {"composed": w.start([executable("pt_bringup", "pt_composed"), *ros],
                                             "all")}
            else:
                nodes = {"controller": w.start(
                    [executable("pt_controller", "controller_node"), *ros], "c")}
                if observer:
                    nodes["observer"] = w.start(
                        [executable("pt_observer", "observer_node"), *ros], "o")
                nodes["plant"] = w.start([executable("pt_plant_sim", "plant_node"), *ros], "p")
            diag = plant_diagnostics(w)
            cli = w.node.create_client(Trigger, "/plant/reset")
            w.spin_for(35.0, ready_and_settled(cli))
            w.spin_for(1.0)
            fut = cli.call_async(Trigger.Request())
            w.spin_for(30.0, fut.done)
            w.spin_for(2.0)  # warm-up
            res = lockstep_rate(w, diag, nodes, seconds)
            res.update({f"rss_mb_{n}": rss_mb(p.pid) for n, p in nodes.items()})
            return res
        finally:
            w.close()


def realtime(rate: float, seconds: float, priority: int = 0) -> tuple[dict, dict]:
    """Example 1 in real time: the plant's timer jitter, missed periods and loop latency
    (sample published -> first control computed from it received) from its /diagnostics,
    and CPU per node; and a bare rclpy timer (:func:`bare_timer`) measured at the same
    time.  ``priority`` > 0 runs the nodes (and the bare timer) with ``sched_priority``
    (SCHED_FIFO).  Returns (plant figures, bare timer figures).
    """
    from std_srvs.srv import Trigger
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        w = World(tmp)
        try:
            common = {"lockstep": False, "rate_hz": rate, "sched_priority": priority}
            params = derived_params(CONFIG / "example1_ntv.yaml", tmp / "p.yaml",
                                    **{"/**": common}, plant={"duration": 0.0, "autostart": False})
            ros = ["--ros-args", "--params-file", str(params)]
            nodes = {"controller": w.start(
                         [executable("pt_controller", "controller_node"), *ros], "c"),
                     "plant": w.start([executable("pt_plant_sim", "plant_node"), *ros], "p")}
            diag = plant_diagnostics(w)
            cli = w.node.create_client(Trigger, "/plant/reset")
            w.spin_for(35.0, ready_and_settled(cli))
            w.spin_for(1.0)
            cpu0 = {n: cpu_s(p.pid) for n, p in nodes.items()}
            fut = cli.call_async(Trigger.Request())
            w.spin_for(30.0, fut.done)
            t0 = time.monotonic()
            bare = _start_bare(rate, seconds + 1.0, priority)
            w.spin_for(seconds + 1.5)
            el = time.monotonic() - t0
            last = diag[-1][1] if diag else {}
            res = {k.removeprefix("timer."): float(v) for k, v in last.items()
                   if k.startswith(("timer.", "latency."))}
            res.update({f"cpu_{n}": (cpu_s(p.pid) - cpu0[n]) / el for n, p in nodes.items()})
            if res.get("ticks"):
                res["missed_fraction"] = res["missed_periods"] / res["ticks"]
            return res, _bare_result(bare, seconds + 60)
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
            rec = w.start([executable("pt_bag", "record_node"), "--out", str(bag),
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
            from pt_bag.bag_io import bag_topics
            got = {k.lstrip("/"): v[1] for k, v in bag_topics(bag).items()}
            sent = json.loads(pub.stdout.strip().splitlines()[-1]).get("sent", {})
            return {"rate_per_topic": rate, "sent": sent, "recorded": got,
                    "lost": sum(int(v) for v in sent.values()) - sum(got.values()),
                    "recorder_rss_mb_end": rss0}
        finally:
            w.close()


def _start_bare(rate: float, seconds: float, priority: int = 0, clock: str = "rclpy"):
    """Start ``_bare_timer.py`` (on a reserved domain of its own); :func:`_bare_result`."""
    cmd = [sys.executable, str(ROOT / "benchmarks/_bare_timer.py"), "--rate", str(rate),
           "--seconds", str(seconds), "--priority", str(priority), "--clock", clock]
    res, env = own_domain_env()
    return res, subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 text=True, env=env)


def _bare_result(started, timeout: float) -> dict:
    res, proc = started
    try:
        out, err = proc.communicate(timeout=timeout)
    finally:
        res.release()
    if proc.returncode != 0:
        raise RuntimeError(f"_bare_timer.py exited {proc.returncode}: {err[-1000:]}")
    return json.loads(out.strip().splitlines()[-1])


def bare_timer(rate: float, seconds: float, priority: int = 0, clock: str = "rclpy") -> dict:
    """The same timer statistics for a bare timer that does nothing (``clock``: an rclpy
    node's timer, or a DeadlineClock with that sleeper).
    """
    return _bare_result(_start_bare(rate, seconds, priority, clock), seconds + 60)


def clock_alternatives(rate: float, seconds: float) -> dict:
    """The bare rclpy timer and the three DeadlineClock sleepers, all four at once."""
    started = {c: _start_bare(rate, seconds, 0, c)
               for c in ("rclpy", "abstime", "relative", "event")}
    return {c: _bare_result(s, seconds + 60) for c, s in started.items()}


def _rounds(results: list[dict]) -> dict:
    """The median of every numeric figure over rounds, its min and max (``spread``) and the
    rounds themselves.
    """
    keys = [k for k, v in results[0].items() if isinstance(v, (int, float))
            and not isinstance(v, bool)]
    out: dict = {}
    spread: dict = {}
    for k in keys:
        vals = [r[k] for r in results if isinstance(r.get(k), (int, float))]
        out[k] = statistics.median(vals)
        spread[k] = [min(vals), max(vals)]
    out.update(spread=spread, rounds=results)
    return out


def _paired(a: list, b: list) -> dict:
    """Median, min and max over rounds of the ratios ``a[i] / b[i]`` (rounds where either is
    missing or b is 0 are left out: ``n`` says how many count).
    """
    r = [x / y for x, y in zip(a, b) if x is not None and y]
    if not r:
        return {"n": 0}
    return {"median": statistics.median(r), "min": min(r), "max": max(r), "n": len(r)}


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
    ap.add_argument("--rounds", type=int, default=5,
                    help="rounds of each real-time case and of the one-process lockstep")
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
    # all nodes in one process (pt_composed), against the two-process ping-pong: in rounds
    pps, comps = [], []
    for _ in range(a.rounds if a.quick else max(a.rounds, 3)):
        pps.append(pingpong(sec, "events"))
        comps.append(lockstep("example1_ntv.yaml", False, sec, "events", composed=True))
    r = _rounds(comps)
    r["pingpong_events"] = _rounds(pps)
    r["ratio_to_pingpong_same_executor"] = _paired([c["steps_per_s"] for c in comps],
                                                   [p["round_trips_per_s"] for p in pps])
    out["lockstep_ex1_events_composed"] = r
    rt_sec = sec if a.quick else max(sec, 30.0)
    for rate, prio in ([(1000.0, 0)] if a.quick else [(500.0, 0), (1000.0, 0)]) + \
            [(1000.0, 50)]:
        key = f"{int(rate)}hz" + (f"_fifo{prio}" if prio else "")
        plants, bares = [], []
        for _ in range(a.rounds):
            p, b = realtime(rate, rt_sec, prio)
            plants.append(p)
            bares.append(b)
        out[f"realtime_{key}"] = _rounds(plants)
        out[f"bare_timer_{key}"] = _rounds(bares)
        out[f"realtime_{key}"]["ratio_to_bare"] = {
            k: _paired([p.get(k) for p in plants], [b.get(k) for b in bares])
            for k in ("jitter_p99_ms", "missed_fraction")}
    alts = [clock_alternatives(1000.0, min(rt_sec, 5.0)) for _ in range(a.rounds)]
    out["clock_alternatives_1000hz"] = {c: _rounds([r[c] for r in alts]) for c in alts[0]}
    for rate in ([1000.0] if a.quick else [1000.0, 2000.0, 4000.0]):
        out[f"recorder_{int(rate)}hz_x2_topics"] = recorder(rate, 2.0 if a.quick else 5.0)
    out["bare_rclpy_node_rss_mb"] = bare_node_rss()
    if not a.quick:
        out["soak_120s"] = soak(120.0)
    report(out, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())

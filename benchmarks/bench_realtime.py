"""Real-time accuracy: ||x|| at tp of 1 kHz real-time episodes, with and without compensation.

    tools/with_env.sh .venv python benchmarks/bench_realtime.py [--quick] [--json]

Each case runs Example 1 (state feedback) or Example 2 (output feedback, observer) in
real time at 1 kHz (``lockstep: false``) as separate node processes, or all nodes in one
process (``pt_composed``), with the controller's ``latency.compensation`` (none | model)
and ``trigger`` (input | timer).  A probe records ``state`` and ``control``; a case reports
``norm_x_at_tp`` (||x|| at the last sample before tp), ``matched`` (samples with a control
stamped with their own time), the plant's /diagnostics at the end (timer, missed periods,
caught-up periods, latency) and the wall time of the episode.  Needs the workspace built.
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
import yaml

from _ros_world import CONFIG, ROOT, World, exe, plant_diagnostics, report

EXAMPLES = {"ex1": ("example1_ntv.yaml", False), "ex2": ("example2_output_feedback.yaml", True)}


def _params(base: str, tmp: Path, controller: dict, duration: float, common: dict) -> Path:
    doc = yaml.safe_load((CONFIG / base).read_text())
    doc["/**"]["ros__parameters"].update({"lockstep": False, **common})
    doc["/**/plant"]["ros__parameters"].update({"duration": duration, "autostart": False})
    doc["/**/controller"]["ros__parameters"].update(controller)
    out = tmp / "p.yaml"
    out.write_text(yaml.safe_dump(doc))
    return out


def episode(case: str, controller: dict, composed: bool = False, duration: float = 6.5,
            timeout: float = 120.0, common: dict | None = None) -> dict:
    """One real-time episode of ``case`` (``ex1`` | ``ex2``); see the module."""
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import Trigger

    base, observer = EXAMPLES[case]
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        w = World(tmp)
        try:
            params = _params(base, tmp, controller, duration, common or {})
            ros = ["--ros-args", "--params-file", str(params)]
            if composed:
                w.start([exe("pt_bringup", "pt_composed"), *ros], "composed")
            else:
                w.start([exe("pt_controller", "controller_node"), *ros], "c")
                if observer:
                    w.start([exe("pt_observer", "observer_node"), *ros], "o")
                w.start([exe("pt_plant_sim", "plant_node"), *ros], "p")
            bag = tmp / "bag"
            # with SCHED_FIFO nodes the recorder gets it too (chrt), or it starves and loses
            # the episode's end: a measurement artefact, not the loop's
            prio = int((common or {}).get("sched_priority", 0))
            rt_prefix = ["chrt", "-f", str(max(prio - 1, 1))] if prio else []
            rec = w.start([*rt_prefix, exe("pt_bag", "record_node"), "--out", str(bag),
                           "--topics", "state", "control"], "rec")
            status: list = []
            w.node.create_subscription(Float64MultiArray, "/plant/status",
                                       lambda m: status.append(tuple(m.data)), 10)
            diag = plant_diagnostics(w)
            cli = w.node.create_client(Trigger, "/plant/reset")
            w.spin_for(30.0, cli.service_is_ready)
            w.spin_for(30.0, lambda: w.node.count_publishers("control") > 0
                       and w.node.count_subscribers("state") >= 2)   # controller, recorder
            w.spin_for(1.5)
            fut = cli.call_async(Trigger.Request())
            w.spin_for(30.0, fut.done)
            t0 = time.monotonic()
            w.spin_for(timeout, lambda: bool(status) and status[-1][2] == 1.0)
            wall = time.monotonic() - t0
            n0 = len(diag)
            w.spin_for(5.0, lambda: len(diag) > n0 + 1)
            last = diag[-1][1] if diag else {}
            for p in w.procs:   # the nodes first: the controller keeps publishing when stale
                if p is not rec:
                    os.killpg(p.pid, signal.SIGINT)
                    p.wait(30)
            os.killpg(rec.pid, signal.SIGINT)   # it writes what it still has queued
            rec.wait(60)
        finally:
            w.close()
        sys.path.insert(0, str(ROOT / "src" / "pt_bag"))
        from pt_bag.bag_io import read_array
        xs = read_array(bag, "state")
        us = read_array(bag, "control")
    state = {float(r[0]): r[1:] for r in xs.data[::-1]}     # first copy of each sample
    control = {float(r[0]) for r in us.data}
    t = np.array(sorted(state))
    tp = 6.0
    before = t[t < tp]
    res = {"samples": int(t.size), "matched": sum(1 for s in t if s in control),
           "wall_s": wall, "episode_s": float(t[-1]) if t.size else 0.0}
    if before.size:
        res["norm_x_at_tp"] = float(np.linalg.norm(state[before[-1]]))
        res["t_at_tp"] = float(before[-1])
    res["final_norm_x"] = float(np.linalg.norm(state[t[-1]])) if t.size else float("nan")
    res.update({k: float(v) for k, v in last.items()
                if k.startswith(("timer.", "latency.", "caught_up"))})
    return res


CASES = {
    # name: (example, controller parameters, composed)
    "ex1_none_timer": ("ex1", {"latency.compensation": "none", "trigger": "timer"}, False),
    "ex1_none_input": ("ex1", {"latency.compensation": "none", "trigger": "input"}, False),
    "ex1_model_timer": ("ex1", {"latency.compensation": "model", "trigger": "timer"}, False),
    "ex1_model_input": ("ex1", {"latency.compensation": "model", "trigger": "input"}, False),
    "ex1_model1_input": ("ex1", {"latency.compensation": "model", "trigger": "input",
                                 "latency.periods": 1}, False),
    "ex2_none_input": ("ex2", {"latency.compensation": "none", "trigger": "input"}, False),
    "ex2_model_input": ("ex2", {"latency.compensation": "model", "trigger": "input"}, False),
    # as on a robot: every node SCHED_FIFO 50 (README, "Real time")
    "ex1_none_fifo50": ("ex1", {"latency.compensation": "none", "sched_priority": 50}, False),
    "ex1_model_fifo50": ("ex1", {"latency.compensation": "model", "sched_priority": 50}, False),
    "ex2_none_fifo50": ("ex2", {"latency.compensation": "none", "sched_priority": 50}, False),
    "ex2_model_fifo50": ("ex2", {"latency.compensation": "model", "sched_priority": 50}, False),
    "ex1_none_composed": ("ex1", {"latency.compensation": "none", "trigger": "input"}, True),
    "ex1_model_composed": ("ex1", {"latency.compensation": "model", "trigger": "input"}, True),
    "ex2_none_composed": ("ex2", {"latency.compensation": "none", "trigger": "input"}, True),
    "ex2_model_composed": ("ex2", {"latency.compensation": "model", "trigger": "input"}, True),
}


#: The cases of ``--quick`` (and of run.py's summary rows): both examples, both compensations.
QUICK = ("ex1_none_input", "ex1_model_input", "ex2_none_input", "ex2_model_input",
         "ex1_none_fifo50", "ex1_model_fifo50", "ex2_none_fifo50", "ex2_model_fifo50")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true", help="only the cases of QUICK")
    ap.add_argument("--case", action="append", help="only these cases")
    ap.add_argument("--repeat", type=int, default=1, help="episodes per case (name_2, ...)")
    a = ap.parse_args(argv)
    out: dict = {"date": time.strftime("%Y-%m-%d %H:%M"), "load_avg": os.getloadavg()[0]}
    for name, (case, ctl, composed) in CASES.items():
        if (a.case and name not in a.case) or (a.quick and not a.case and name not in QUICK):
            continue
        ctl = dict(ctl)
        common = {"sched_priority": ctl.pop("sched_priority")} if "sched_priority" in ctl else {}
        for i in range(a.repeat):
            out[name + (f"_{i + 1}" if i else "")] = episode(case, ctl, composed, common=common)
    report(out, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())

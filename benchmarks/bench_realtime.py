"""Real-time accuracy: ||x|| at tp of 1 kHz real-time episodes, with and without compensation.

    tools/with_env.sh .venv python benchmarks/bench_realtime.py [--quick] [--json]
        [--case NAME ...] [--episodes N]

Each case runs Example 1 (state feedback) or Example 2 (output feedback, observer) in
real time at 1 kHz (``lockstep: false``) as separate node processes, or all nodes in one
process (``pt_composed``), with the controller's ``latency.compensation`` (``auto``, the
default: plans on the state, none on an estimate | plan | none | model),
``trigger`` (input | timer) and ``sched_priority``.  The nodes of a case are started once
and run ``--episodes`` episodes (default 5), each begun by the plant's ``~/reset``
after each the controller and the observer are reset too: the controller does not
publish its stale control while it waits, and neither has to see the new episode's t = 0,
which an input queue that keeps the newest sample only may skip).
The cases of one summary row (a compensated case and its uncompensated reference,
consecutive in :data:`QUICK`) are started together and take turns, one episode each, so
that both see the same load.  ``record_node`` records ``state`` and
``control``; each episode reports ``norm_x_at_tp`` (||x|| at the last sample before tp),
``matched`` (samples with a control stamped with their own time), ``samples`` and the
plant's ``/diagnostics`` at its end (timer, caught-up periods, latency).  Each case gives
the median, min and max of every figure over its episodes (``summary``).  Needs the
workspace built.
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pt_ros_common.services import ready_and_settled
from pt_ros_common.testing import derived_params, executable

from _ros_world import CONFIG, World, plant_diagnostics, report

EXAMPLES = {"ex1": ("example1_ntv.yaml", False), "ex2": ("example2_output_feedback.yaml", True)}
TP = 6.0
DURATION = 6.5

CASES = {
    # name: (example, controller parameters, composed, sched_priority)
    "ex1_none_timer": ("ex1", {"latency.compensation": "none", "trigger": "timer"}, False, 0),
    "ex1_none_input": ("ex1", {"latency.compensation": "none"}, False, 0),
    "ex1_auto_input": ("ex1", {}, False, 0),   # the defaults: plans on the state
    "ex1_model_timer": ("ex1", {"latency.compensation": "model", "trigger": "timer"}, False, 0),
    "ex1_model_input": ("ex1", {"latency.compensation": "model"}, False, 0),
    "ex1_model1_input": ("ex1", {"latency.compensation": "model", "latency.periods": 1},
                         False, 0),
    "ex2_none_input": ("ex2", {"latency.compensation": "none"}, False, 0),
    "ex2_model_input": ("ex2", {"latency.compensation": "model"}, False, 0),
    "ex2_plan_input": ("ex2", {"latency.compensation": "plan"}, False, 0),
    # as on a robot: every node SCHED_FIFO 50 (docs/realtime.md)
    "ex1_none_fifo50": ("ex1", {"latency.compensation": "none"}, False, 50),
    "ex1_auto_fifo50": ("ex1", {}, False, 50),
    "ex1_model_fifo50": ("ex1", {"latency.compensation": "model"}, False, 50),
    "ex2_none_fifo50": ("ex2", {"latency.compensation": "none"}, False, 50),
    "ex2_model_fifo50": ("ex2", {"latency.compensation": "model"}, False, 50),
    "ex1_none_composed": ("ex1", {"latency.compensation": "none"}, True, 0),
    "ex1_auto_composed": ("ex1", {}, True, 0),
    "ex1_model_composed": ("ex1", {"latency.compensation": "model"}, True, 0),
    # the defaults on an estimate are no compensation (auto): none is the default case
    "ex2_none_composed": ("ex2", {"latency.compensation": "none"}, True, 0),
    "ex2_model_composed": ("ex2", {"latency.compensation": "model"}, True, 0),
    "ex2_plan_composed": ("ex2", {"latency.compensation": "plan"}, True, 0),
    "ex2_none_composed_fifo50": ("ex2", {"latency.compensation": "none"}, True, 50),
    "ex2_model_composed_fifo50": ("ex2", {"latency.compensation": "model"}, True, 50),
}

#: The cases of ``--quick`` and of run.py's summary rows: Example 1 with the defaults and
#: its uncompensated reference, as separate processes; Example 2 in one process, where the
#: defaults are no compensation (``auto`` on an estimate), so its case is its own reference.
QUICK = ("ex1_none_input", "ex1_auto_input", "ex1_none_fifo50", "ex1_auto_fifo50",
         "ex2_none_composed", "ex2_none_composed_fifo50")

#: Figures of an episode summarised over the episodes of a case.
FIGURES = ("norm_x_at_tp", "matched", "samples", "latency.p50_ms", "latency.p99_ms",
           "timer.jitter_p99_ms", "timer.missed_periods", "timer.caught_up_periods")


def _params(base: str, tmp: Path, controller: dict, common: dict) -> Path:
    return derived_params(CONFIG / base, tmp / "p.yaml", **{"/**": {"lockstep": False, **common}},
                          plant={"duration": DURATION, "autostart": False}, controller=controller)


class Case:
    """The nodes of one case on a private ROS domain, running one episode at a time."""

    def __init__(self, name: str) -> None:
        from std_msgs.msg import Float64MultiArray
        from std_srvs.srv import Trigger
        self.name = name
        example, controller, composed, prio = CASES[name]
        base, observer = EXAMPLES[example]
        self._dir = tempfile.TemporaryDirectory()
        tmp = Path(self._dir.name)
        self.bag = tmp / "bag"
        self.w = w = World(tmp)
        common = {"sched_priority": prio} if prio else {}
        params = _params(base, tmp, controller, common)
        ros = ["--ros-args", "--params-file", str(params)]
        if composed:
            w.start([executable("pt_bringup", "pt_composed"), *ros], "composed")
        else:
            w.start([executable("pt_controller", "controller_node"), *ros], "c")
            if observer:
                w.start([executable("pt_observer", "observer_node"), *ros], "o")
            w.start([executable("pt_plant_sim", "plant_node"), *ros], "p")
        # with SCHED_FIFO nodes the recorder gets it too (chrt), or it starves and loses
        # the episode's end: a measurement artefact, not the loop's
        rt_prefix = ["chrt", "-f", str(max(prio - 1, 1))] if prio else []
        self.rec = w.start([*rt_prefix, executable("pt_bag", "record_node"), "--out", str(self.bag),
                            "--topics", "state", "control"], "rec")
        self.status: list = []
        w.node.create_subscription(Float64MultiArray, "/plant/status",
                                   lambda m: self.status.append(tuple(m.data)), 10)
        self.diag = plant_diagnostics(w)
        self.reset = w.node.create_client(Trigger, "/plant/reset")
        self.quiet = [w.node.create_client(Trigger, f"/{n}/reset")
                      for n in ("controller", "observer")[:2 if observer else 1]]
        w.spin_for(65.0, ready_and_settled([self.reset, *self.quiet]))
        w.spin_for(60.0, lambda: w.node.count_publishers("control") > 0
                   and w.node.count_subscribers("state") >= 2)   # controller, recorder
        w.spin_for(1.0)
        self.episodes: list[dict] = []

    def episode(self, timeout: float = 120.0) -> None:
        """Run one episode (reset, wait for its end, take the plant's report of it)."""
        from std_srvs.srv import Trigger
        w = self.w
        self.status.clear()
        fut = self.reset.call_async(Trigger.Request())
        w.spin_for(30.0, fut.done)
        t0 = time.monotonic()
        w.spin_for(timeout, lambda: bool(self.status) and self.status[-1][2] == 1.0)
        wall = time.monotonic() - t0
        n0 = len(self.diag)   # the next report is of this finished episode
        w.spin_for(5.0, lambda: len(self.diag) > n0 and self.diag[-1][1].get("done") == "True")
        last = self.diag[-1][1] if len(self.diag) > n0 else {}
        for cli in self.quiet:   # no stale controls until the next; a clean start for it
            fut = cli.call_async(Trigger.Request())
            w.spin_for(30.0, fut.done)
        res = {"wall_s": wall}
        res.update({k: float(v) for k, v in last.items() if k.startswith(("timer.", "latency."))})
        self.episodes.append(res)

    def close(self) -> list[dict]:
        """Stop the nodes, then the recorder; add each episode's figures from the bag."""
        w = self.w
        try:
            for p in w.procs:   # the nodes first: the controller keeps publishing when stale
                if p is not self.rec:
                    os.killpg(p.pid, signal.SIGINT)
                    p.wait(30)
            os.killpg(self.rec.pid, signal.SIGINT)   # it writes what it still has queued
            self.rec.wait(60)
        finally:
            w.close()
        from pt_bag.bag_io import read_array
        states = _split_episodes(read_array(self.bag, "state").data)
        controls = _split_episodes(read_array(self.bag, "control").data)
        self._dir.cleanup()
        for i, ep in enumerate(self.episodes):
            xs = states[i] if i < len(states) else np.zeros((0, 2))
            us = controls[i] if i < len(controls) else np.zeros((0, 2))
            ep.update(_accuracy(xs, us))
        return self.episodes


def _split_episodes(rows: np.ndarray) -> list[np.ndarray]:
    """The rows of a bag topic cut where the sample time goes back (a new episode)."""
    if rows.size == 0:
        return []
    t = rows[:, 0]   # one publisher's sample times increase within an episode
    starts = [0] + [i for i in range(1, t.size) if t[i] < t[i - 1]]
    return [rows[a:b] for a, b in zip(starts, starts[1:] + [t.size])]


def _accuracy(xs: np.ndarray, us: np.ndarray) -> dict:
    state = {float(r[0]): r[1:] for r in xs[::-1]}     # the first copy of each sample
    control = {float(r[0]) for r in us}
    t = np.array(sorted(state))
    before = t[t < TP]
    res = {"samples": int(t.size), "matched": sum(1 for s in t if s in control),
           "episode_s": float(t[-1]) if t.size else 0.0}
    if before.size:
        res["norm_x_at_tp"] = float(np.linalg.norm(state[before[-1]]))
        res["t_at_tp"] = float(before[-1])
    return res


def summarise(episodes: list[dict]) -> dict:
    """Median, min and max of each figure over the episodes that have it."""
    out: dict = {"episodes": len(episodes)}
    for key in FIGURES:
        vals = [e[key] for e in episodes if key in e and np.isfinite(e[key])]
        if vals:
            out[key] = {"median": statistics.median(vals), "min": min(vals), "max": max(vals),
                        "n": len(vals)}
    return out


def _rows(names: list[str]) -> list[list[str]]:
    """The cases grouped by summary row: a compensated case with the case before it when that
    is its uncompensated reference (same name with ``none`` for ``auto``, ``model`` or
    ``plan``), else alone.
    """
    groups: list[list[str]] = []
    for name in names:
        ref = name
        for mode in ("_auto", "_model", "_plan"):
            ref = ref.replace(mode, "_none", 1)
        if groups and ref != name and groups[-1][-1] == ref and len(groups[-1]) == 1:
            groups[-1].append(name)
        else:
            groups.append([name])
    return groups


def run_cases(names: list[str], episodes: int) -> dict:
    """Run ``episodes`` episodes of each case: the cases of a row started together, taking
    turns (one episode each per round), then stopped.
    """
    out: dict = {}
    for group in _rows(names):
        cases = []
        try:
            for name in group:
                cases.append(Case(name))
            for _ in range(episodes):
                for case in cases:
                    case.episode()
        finally:
            for case in cases:
                out[case.name] = {"episodes": case.close()}
    for name in out:
        out[name]["summary"] = summarise(out[name]["episodes"])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true", help="only the cases of QUICK")
    ap.add_argument("--case", action="append", help="only these cases")
    ap.add_argument("--episodes", type=int, default=5, help="episodes per case (>= 1)")
    a = ap.parse_args(argv)
    names = [n for n in CASES if (n in a.case if a.case else (not a.quick or n in QUICK))]
    out: dict = {"date": time.strftime("%Y-%m-%d %H:%M"), "load_avg_start": os.getloadavg()}
    out.update(run_cases(names, max(1, a.episodes)))
    out["load_avg_end"] = os.getloadavg()
    report(out, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())

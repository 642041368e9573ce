"""The main job: a paper example as node processes, recorded, plotted and scored.

::

    python -m pt_bringup.demo --example 1        # make demo
    python -m pt_bringup.demo --example 2        # output feedback: plant, observer, controller
    python -m pt_bringup.demo --example arm      # a MuJoCo arm, every joint (robot_demo)

starts ``record_node``, ``controller_node`` (and ``observer_node`` for output
feedback) and ``plant_node`` from the install tree, each in its own process on
a ROS domain reserved for the run (:mod:`pt_ros_common.domain`; localhost discovery),
activates the recorder once the nodes publish (it returns matched with every publisher),
runs one lockstep episode, waits until the recorder's ``/diagnostics`` count every sample,
stops it, and writes into ``runs/<timestamp>-<example>/``: the bag (``bag/``), the PNG
figures, ``metrics.json`` and ``trajectory.csv``.  It prints the metrics table.

Exit code 1, naming the check, when: a recorded value is NaN or Inf; in lockstep, a sample
of pt_core's sampled-data simulation of the same file is missing or a control differs by
more than 1e-12 relative; in real time, fewer than ``--min-matched`` of the samples have a
control of their own; with a reference (examples 4 and 5) a segment's ||x - r|| at its
reach time is not below 1e-6 (:func:`pt_core.metrics.segment_verdicts`); the recorder does
not get every sample; a node reports a foreign publisher or a duplicate node name (another
graph on the domain).  Exit code 2 for a bad parameter file.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime as _dt
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from pt_bringup.examples import EXAMPLES, ROBOT_EXAMPLES, is_robot_file, resolve_config
from pt_ros_common.install import executable


class _Processes:
    """Node processes started by the demo, each in its own process group."""

    def __init__(self, out: Path, env: dict) -> None:
        self.out, self.env, self.procs = out, env, []

    def start(self, name: str, cmd: list[str]) -> subprocess.Popen:
        log = open(self.out / f"{name}.log", "w")
        p = subprocess.Popen(cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                             start_new_session=True)
        p.name = name  # type: ignore[attr-defined]
        self.procs.append(p)
        return p

    def check(self) -> None:
        for p in self.procs:
            if p.poll() not in (None, 0):
                tail = (self.out / f"{p.name}.log").read_text()[-2000:]
                raise RuntimeError(f"{p.name} exited with code {p.returncode}:\n{tail}")

    def stop(self, p: subprocess.Popen, timeout: float = 15.0) -> None:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()

    def stop_all(self) -> None:
        for p in reversed(self.procs):
            self.stop(p)


#: How long the recorder may make no progress after the episode before its bag is short.
RECORDER_STALL_S = 30.0


def _wait(node, executor, cond, timeout: float, what: str, procs: _Processes) -> None:
    end = time.monotonic() + timeout
    while not cond():
        procs.check()
        if time.monotonic() > end:
            raise RuntimeError(f"timed out after {timeout:.0f} s waiting for {what}")
        executor.spin_once(timeout_sec=0.05)


def _statuses(msgs, key_prefix: str = "pt_control: "):
    """``{node: {key: value}}`` of the latest pt_control statuses on /diagnostics."""
    latest: dict[str, dict[str, str]] = {}
    for arr in msgs:
        for st in arr.status:
            if st.name.startswith(key_prefix):
                latest[st.name[len(key_prefix):]] = {kv.key: kv.value for kv in st.values}
    return latest


def intrusions(msgs) -> list[str]:
    """The pt_control nodes whose /diagnostics counted a foreign publisher or a duplicate name."""
    found = []
    for name, values in _statuses(msgs).items():
        for event in ("foreign_publisher", "duplicate_node_name"):
            if int(values.get(f"events.{event}", "0")) > 0:
                found.append(f"{name}: {event}")
    return sorted(found)


@contextlib.contextmanager
def ros_graph(out: Path, name: str = "demo"):
    """A ROS domain reserved for the run (localhost discovery), the node processes' logs in
    ``out``, a probe node: yields ``(procs, node, executor)``; at the end every started
    process is stopped and the domain released.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from pt_ros_common.domain import reserve_domain

    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    given = env.get("ROS_DOMAIN_ID")
    reservation = reserve_domain(int(given) if given else None)
    for warning in reservation.warnings:
        print(f"demo: warning: {warning}", file=sys.stderr)
    env["ROS_DOMAIN_ID"] = str(reservation.domain)
    env["ROS_HOME"] = str(out / "ros_home")
    env["PYTHONUNBUFFERED"] = "1"
    procs = _Processes(out, env)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=reservation.domain)
    node = rclpy.create_node(name, context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    try:
        print(f"demo: ROS_DOMAIN_ID={reservation.domain}, localhost discovery, logs in {out}")
        yield procs, node, executor
    finally:
        procs.stop_all()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        reservation.release()


def _run_nodes(params: Path, out: Path, uses_observer: bool, realtime: bool,
               timeout: float) -> Path:
    with ros_graph(out) as (procs, node, executor):
        return _episode(procs, node, executor, params, out, uses_observer, realtime, timeout)


def _episode(procs: _Processes, node, executor, params: Path, out: Path, uses_observer: bool,
             realtime: bool, timeout: float) -> Path:
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import Trigger

    from pt_bringup.lifecycle_manager import Refused, bring_up
    from pt_ros_common.qos import STATUS_QOS
    from pt_ros_common.services import ready_and_settled

    mode = ["-p", "lockstep:=false"] if realtime else []
    bag = out / "bag"
    status: list = []
    diagnostics: list = []
    node.create_subscription(Float64MultiArray, "/plant/status", status.append, 100)
    node.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, STATUS_QOS)
    recorded = ["/state", "/control"] + (["/state_estimate"] if uses_observer else [])
    procs.start("record_node", [executable("pt_bag", "record_node"), "--out", str(bag),
                                "--ros-args", "-p", "managed:=true",
                                "-p", f"require_topics:=[{','.join(recorded)}]"])
    ros = ["--ros-args", "--params-file", str(params), *mode]
    procs.start("controller", [executable("pt_controller", "controller_node"), *ros])
    if uses_observer:
        procs.start("observer", [executable("pt_observer", "observer_node"), *ros])
    procs.start("plant", [executable("pt_plant_sim", "plant_node"), *ros,
                          "-p", "autostart:=false", "-p", "wait_for_node:=/record_node"])
    _wait(node, executor, lambda: all(node.count_publishers(t) > 0 for t in recorded),
          60.0, "the nodes to publish their topics", procs)
    try:   # the recorder's activation returns once it is matched with every publisher
        bring_up(node, executor, ["record_node"], ["record_node"], 60.0)
    except Refused as exc:
        raise RuntimeError(f"the recorder did not start: {exc}") from None
    cli = node.create_client(Trigger, "/plant/reset")
    _wait(node, executor, ready_and_settled(cli), 35.0, "/plant/reset", procs)
    fut = cli.call_async(Trigger.Request())
    _wait(node, executor, fut.done, 30.0, "the plant to start", procs)
    t0 = time.monotonic()
    _wait(node, executor, lambda: (bool(status) and status[-1].data[2] == 1.0)
          or bool(intrusions(diagnostics)), timeout, "the episode to finish", procs)
    bad = intrusions(diagnostics)
    if bad:   # a held loop would never finish: say why at once
        raise RuntimeError(f"another publisher or node joined this run's graph: {bad}")
    elapsed = time.monotonic() - t0
    steps = int(status[-1].data[1])
    print(f"demo: episode of {steps} samples in {elapsed:.1f} s wall "
          f"({steps / max(elapsed, 1e-9):.0f} samples/s)")
    need = {"/state": steps + 1} if realtime else {t: steps + 1 for t in recorded}

    def have() -> dict:
        rec = _statuses(diagnostics).get("/record_node", {})
        return {t: int(rec.get(f"recorded.{t}", "0")) for t in need}

    # a slow recorder (a loaded machine) is waited for as long as it makes progress; a
    # recorder that stops short of the episode lost samples, and the run fails
    def complete() -> bool:
        return all(h >= need[t] for t, h in have().items())

    last, since = have(), time.monotonic()
    while not complete() and time.monotonic() - since < RECORDER_STALL_S:
        procs.check()
        executor.spin_once(timeout_sec=0.05)
        if have() != last:
            last, since = have(), time.monotonic()
    if not complete():
        raise RuntimeError(f"the recorder has {have()} messages, the episode published "
                           f"{need}: it lost samples (no progress for "
                           f"{RECORDER_STALL_S:.0f} s)")
    bad = intrusions(diagnostics)
    if bad:
        raise RuntimeError(f"another publisher or node joined this run's graph: {bad}")
    procs.stop(procs.procs[0], timeout=90.0)  # it writes what it still has queued
    return bag


def analyse(bag: Path, params: Path, out: Path, check_reference: bool = True) -> dict:
    """Metrics, plots and the pt_core cross-check of a recorded run."""
    from pt_bag.bag_io import read_trajectory
    from pt_core.config import ClosedLoopConfig
    from pt_core.report import write_report
    from pt_core.simulate import simulate_sampled

    cfg = ClosedLoopConfig.from_file(str(params))
    tr = read_trajectory(bag, cfg.controller,
                         estimate_topic="state_estimate" if cfg.uses_observer else None)
    extra = {}
    if check_reference:
        ref = simulate_sampled(cfg)
        both, i_run, i_ref = np.intersect1d(tr.t, ref.t, return_indices=True)
        scale = np.maximum(np.abs(ref.u[i_ref]), 1e-300)
        extra["samples_recorded_vs_pt_core"] = f"{tr.t.size}/{ref.t.size}"
        extra["max_rel_diff_u_vs_pt_core"] = float(np.max(np.abs(tr.u[i_run] - ref.u[i_ref])
                                                          / scale))
    return write_report(str(out), tr, cfg.tp, cfg.T, title=params.stem, extra=extra)


#: Lockstep runs equal pt_core's ``simulate_sampled`` (bit for bit; the tests require 1e-12).
REFERENCE_RTOL = 1e-12
#: Real time: the share of the episode's samples that must have a control stamped with their
#: time (the rest were computed on an older sample), below which the run fails.
MIN_MATCHED_SHARE = 0.9


def reference_failure(metrics: dict, realtime_samples: int | None = None,
                      min_matched: float = MIN_MATCHED_SHARE) -> str | None:
    """Why the recorded run fails its checks, or ``None``.

    Every run: no NaN or Inf anywhere.  Lockstep (``samples_recorded_vs_pt_core`` present):
    the run holds every sample of pt_core's simulation and its controls agree to
    :data:`REFERENCE_RTOL` relative.  Real time (``realtime_samples``, the samples the plant
    published): at least ``min_matched`` of them have a control of their own.
    """
    if not metrics.get("finite", True):
        return "a recorded value is NaN or Inf"
    if realtime_samples is not None:
        share = metrics["samples"] / max(realtime_samples, 1)
        if share < min_matched:
            return (f"only {metrics['samples']} of {realtime_samples} samples have a control "
                    f"of their own ({share:.2%} < {min_matched:.0%})")
    if "samples_recorded_vs_pt_core" not in metrics:
        return None
    got, want = metrics["samples_recorded_vs_pt_core"].split("/")
    if got != want:
        return f"{got} of the {want} samples of pt_core's simulation were recorded"
    diff = metrics["max_rel_diff_u_vs_pt_core"]
    if not diff <= REFERENCE_RTOL:  # NaN fails too
        return f"the recorded control differs from pt_core's by {diff} > {REFERENCE_RTOL} relative"
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point (``make demo EXAMPLE=...``); 1 when a check fails (see the module)."""
    ap = argparse.ArgumentParser(prog="demo", description=__doc__.split("\n\n")[0])
    ap.add_argument("--example", default="1", choices=sorted(EXAMPLES | ROBOT_EXAMPLES))
    ap.add_argument("--params-file", default=None, help="use this file instead of an example")
    ap.add_argument("--out", default=None, help="run directory (default runs/<time>-<name>)")
    ap.add_argument("--realtime", action="store_true", help="real-time mode instead of lockstep")
    ap.add_argument("--timeout", type=float, default=600.0, help="episode timeout (s)")
    ap.add_argument("--min-matched", type=float, default=MIN_MATCHED_SHARE,
                    help="real time: share of samples that must have a control of their own "
                         "(default %(default)s)")
    ap.add_argument("--tolerance", type=float, default=None,
                    help="a MuJoCo robot: the bound on each joint's |e(tp)| (default 1e-8)")
    ap.add_argument("--figure", default=None, help="a MuJoCo robot: also write the joints' "
                                                   "figure to this path")
    args = ap.parse_args(argv)
    from pt_core.config import ClosedLoopConfig
    from pt_core.report import format_metrics
    try:
        params = resolve_config("" if args.params_file else args.example, args.params_file or "")
        if is_robot_file(params):
            from pt_bringup import robot_demo
            stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
            out = Path(args.out or Path("runs") / f"{stamp}-{params.stem}").resolve()
            return robot_demo.main(params, out, args.tolerance or robot_demo.TOLERANCE,
                                   args.timeout, Path(args.figure) if args.figure else None)
        cfg = ClosedLoopConfig.from_file(str(params))
    except ValueError as exc:
        print(f"demo: bad parameter file: {exc}", file=sys.stderr)
        return 2
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = Path(args.out or Path("runs") / f"{stamp}-{params.stem}").resolve()
    out.mkdir(parents=True, exist_ok=True)
    print(f"demo: {params.name} -> {out}")
    try:
        bag = _run_nodes(params, out, cfg.uses_observer, args.realtime, args.timeout)
        metrics = analyse(bag, params, out, check_reference=not args.realtime)
    except RuntimeError as exc:
        print(f"demo: failed: {exc}", file=sys.stderr)
        return 1
    table, missed = format_metrics(metrics)
    print(f"\n{table}")
    print(f"\nbag: {bag}\nplots: {', '.join(sorted(p.name for p in out.glob('*.png')))}")
    steps = int(round(cfg.plant["duration"] * cfg.plant["rate_hz"])) + 1
    failure = reference_failure(metrics, steps if args.realtime else None, args.min_matched)
    if failure is None and missed:
        failure = f"{missed} segment(s) missed the setpoint at the reach time"
    if failure is not None:
        print(f"demo: failed: {failure}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

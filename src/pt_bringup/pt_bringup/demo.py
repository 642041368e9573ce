"""The main job: a paper example as node processes, recorded, plotted and scored.

::

    python -m pt_bringup.demo --example 1        # make demo
    python -m pt_bringup.demo --example 2        # output feedback: plant, observer, controller

starts ``record_node``, ``controller_node`` (and ``observer_node`` for output
feedback) and ``plant_node`` from the install tree, each in its own process on
a private ROS domain (localhost discovery), runs one lockstep episode, stops
the recorder, and writes into ``runs/<timestamp>-<example>/``: the bag
(``bag/``), the PNG figures, ``metrics.json`` and ``trajectory.csv``.  It
prints the metrics table, and checks the recorded control sequence against
pt_core's sampled-data simulation of the same parameter file (exit code 1 when a sample is
missing or a control differs by more than 1e-12 relative).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from pt_bringup.examples import EXAMPLES, resolve_config


def _exe(pkg: str, exe: str) -> str:
    from ament_index_python.packages import get_package_prefix
    return os.path.join(get_package_prefix(pkg), "lib", pkg, exe)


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


def _wait(node, executor, cond, timeout: float, what: str, procs: _Processes) -> None:
    end = time.monotonic() + timeout
    while not cond():
        procs.check()
        if time.monotonic() > end:
            raise RuntimeError(f"timed out after {timeout:.0f} s waiting for {what}")
        executor.spin_once(timeout_sec=0.05)


def _run_nodes(params: Path, out: Path, uses_observer: bool, realtime: bool,
               timeout: float) -> Path:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import Trigger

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
    domain = int(env["ROS_DOMAIN_ID"])
    mode = ["-p", "lockstep:=false"] if realtime else []
    bag = out / "bag"
    procs = _Processes(out, env)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("demo", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    status: list = []
    node.create_subscription(Float64MultiArray, "/plant/status", status.append, 100)
    try:
        print(f"demo: ROS_DOMAIN_ID={domain}, localhost discovery, logs in {out}")
        procs.start("record_node", [_exe("pt_bag", "record_node"), "--out", str(bag)])
        ros = ["--ros-args", "--params-file", str(params), *mode]
        procs.start("controller", [_exe("pt_controller", "controller_node"), *ros])
        if uses_observer:
            procs.start("observer", [_exe("pt_observer", "observer_node"), *ros])
        procs.start("plant", [_exe("pt_plant_sim", "plant_node"), *ros,
                              "-p", "autostart:=false"])

        def recorder_ready() -> bool:
            topics = ["state", "control"] + (["state_estimate"] if uses_observer else [])
            return all(any(i.node_name == "record_node"
                           for i in node.get_subscriptions_info_by_topic("/" + t))
                       and node.count_publishers("/" + t) > 0 for t in topics)

        _wait(node, executor, recorder_ready, 60.0, "the recorder and nodes to connect", procs)
        time.sleep(1.0)  # let the recorder's readers match every writer
        cli = node.create_client(Trigger, "/plant/reset")
        _wait(node, executor, cli.service_is_ready, 30.0, "/plant/reset", procs)
        fut = cli.call_async(Trigger.Request())
        _wait(node, executor, fut.done, 30.0, "the plant to start", procs)
        t0 = time.monotonic()
        _wait(node, executor, lambda: bool(status) and status[-1].data[2] == 1.0, timeout,
              "the episode to finish", procs)
        elapsed = time.monotonic() - t0
        steps = int(status[-1].data[1])
        print(f"demo: episode of {steps} samples in {elapsed:.1f} s wall "
              f"({steps / max(elapsed, 1e-9):.0f} samples/s)")
        time.sleep(1.0)  # last messages reach the recorder
        procs.stop(procs.procs[0], timeout=90.0)  # it writes what it still has queued
    finally:
        procs.stop_all()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        reservation.release()
    return bag


def _unique(arr) -> tuple[np.ndarray, np.ndarray]:
    """Samples by time, first occurrence (lockstep retransmissions are identical)."""
    t, idx = np.unique(arr.t, return_index=True)
    return t, arr.data[idx, 1:]


def analyse(bag: Path, params: Path, out: Path, check_reference: bool = True) -> dict:
    """Metrics, plots and the pt_core cross-check of a recorded run."""
    from pt_bag.bag_io import read_array
    from pt_core.config import ClosedLoopConfig
    from pt_core.report import write_report
    from pt_core.simulate import Trajectory, simulate_sampled

    cfg = ClosedLoopConfig.from_file(str(params))
    t, x = _unique(read_array(bag, "state"))
    tu, u = _unique(read_array(bag, "control"))
    common = np.intersect1d(t, tu)
    xs = x[np.searchsorted(t, common)]
    us = u[np.searchsorted(tu, common), 0]
    xhat = None
    if cfg.uses_observer:
        te, xe = _unique(read_array(bag, "state_estimate"))
        xhat = xe[np.searchsorted(te, common)]
    tr = Trajectory(common, xs, us, xs[:, 0], xhat)
    extra = {}
    if check_reference:
        ref = simulate_sampled(cfg)
        both, i_run, i_ref = np.intersect1d(common, ref.t, return_indices=True)
        scale = np.maximum(np.abs(ref.u[i_ref]), 1e-300)
        extra["samples_recorded_vs_pt_core"] = f"{common.size}/{ref.t.size}"
        extra["max_rel_diff_u_vs_pt_core"] = float(np.max(np.abs(us[i_run] - ref.u[i_ref])
                                                          / scale))
    return write_report(str(out), tr, cfg.tp, cfg.T, title=params.stem, extra=extra)


#: Lockstep runs equal pt_core's ``simulate_sampled`` (bit for bit; the tests require 1e-12).
REFERENCE_RTOL = 1e-12


def reference_failure(metrics: dict) -> str | None:
    """Why the recorded run fails the check against pt_core, or ``None`` (also when unchecked).

    The run must hold every sample of the simulation and its controls must agree to
    :data:`REFERENCE_RTOL` relative.
    """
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
    """Entry point (``make demo EXAMPLE=...``); 1 when the run fails the check against pt_core."""
    ap = argparse.ArgumentParser(prog="demo", description=__doc__.split("\n\n")[0])
    ap.add_argument("--example", default="1", choices=sorted(EXAMPLES))
    ap.add_argument("--params-file", default=None, help="use this file instead of an example")
    ap.add_argument("--out", default=None, help="run directory (default runs/<time>-<name>)")
    ap.add_argument("--realtime", action="store_true", help="real-time mode instead of lockstep")
    ap.add_argument("--timeout", type=float, default=600.0, help="episode timeout (s)")
    args = ap.parse_args(argv)
    from pt_core.config import ClosedLoopConfig
    try:
        params = resolve_config("" if args.params_file else args.example, args.params_file or "")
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
    width = max(len(k) for k in metrics)
    print(f"\n{'metric':<{width}}  value")
    print(f"{'-' * width}  {'-' * 24}")
    for key, val in metrics.items():
        print(f"{key:<{width}}  {val}")
    print(f"\nbag: {bag}\nplots: {', '.join(sorted(p.name for p in out.glob('*.png')))}")
    failure = reference_failure(metrics)
    if failure is not None:
        print(f"demo: failed: {failure}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

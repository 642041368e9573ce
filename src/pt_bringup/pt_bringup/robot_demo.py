"""The MuJoCo robot demo: every joint to its target in tp, as node processes, scored.

::

    python -m pt_bringup.demo --example arm          # make demo EXAMPLE=arm

starts ``mujoco_sim_node`` (the two-link arm of pt_mujoco_sim), ``bridge_node`` and one
``controller_node`` per joint (``/joint1/controller``, ...) from the install tree on a ROS
domain reserved for the run, runs one episode, and prints for each joint its target, q at
tp and |e(tp)| against ``--tolerance``; writes ``trajectory.csv``, ``metrics.json`` and
``joints.png`` (each joint, its target dashed, tp marked) into ``runs/<time>-<name>/``.

Exit code 1, naming the check, when a joint's |e(tp)| is above the tolerance (or not
finite), the divergence guard stopped the robot, a node died, or (lockstep) a recorded
sample differs from :func:`pt_mujoco_sim.episode.run_lockstep` of the same file.  Exit
code 2 for a bad parameter file.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Optional

import numpy as np

#: The demo's default bound on |e(tp)| per joint (lockstep arm with computed torque:
#: measured 1.3e-11).
TOLERANCE = 1e-8


def _run(params: Path, robot: dict, out: Path, timeout: float) -> dict:
    """Run the nodes; ``{chain: (t, x)}``, the commands, the bridge's last diagnostics."""
    from pt_bringup.demo import ros_graph
    with ros_graph(out, "robot_demo") as (procs, node, executor):
        return _episode(procs, node, executor, params, robot, timeout)


def _episode(procs, node, executor, params: Path, robot: dict, timeout: float) -> dict:
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import Trigger

    from pt_bringup.demo import _statuses, _wait
    from pt_core.joint import BRIDGE
    from pt_core.robot import SIM
    from pt_ros_common.install import executable
    from pt_ros_common.messages import samples_by_time
    from pt_ros_common.qos import DATA_QOS, STATUS_QOS
    from pt_ros_common.services import ready_and_settled

    chains = robot["chains"]
    topics = [chains.topic(i, "state") for i in range(len(chains.names))]
    boxes = {t: [] for t in topics}
    for t in topics:
        node.create_subscription(Float64MultiArray, t, boxes[t].append, DATA_QOS)
    commands: list = []
    node.create_subscription(Float64MultiArray, chains.commands_topic, commands.append, 10000)
    status: list = []
    node.create_subscription(Float64MultiArray, f"/{SIM}/status", status.append, 10000)
    diagnostics: list = []
    node.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, STATUS_QOS)
    ros = ["--ros-args", "--params-file", str(params)]
    for name in ([] if chains.single else chains.names):
        procs.start(f"controller_{name}", [executable("pt_controller", "controller_node"), *ros,
                                           "-r", f"__ns:=/{name}"])
    if chains.single:
        procs.start("controller", [executable("pt_controller", "controller_node"), *ros])
    procs.start("bridge", [executable("pt_ros2_control_bridge", "bridge_node"), *ros])
    procs.start("mujoco_sim", [executable("pt_mujoco_sim", "mujoco_sim_node"), *ros,
                               "-p", "autostart:=false"])
    _wait(node, executor, lambda: all(node.count_publishers(t) > 0 for t in topics), 60.0,
          "the bridge's state topics", procs)
    cli = node.create_client(Trigger, f"/{SIM}/reset")
    _wait(node, executor, ready_and_settled(cli), 35.0, f"/{SIM}/reset", procs)
    end = time.monotonic() + 1.0          # the probe's readers match every writer
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    fut = cli.call_async(Trigger.Request())
    _wait(node, executor, fut.done, 30.0, "the simulator to start", procs)
    t0 = time.monotonic()
    _wait(node, executor, lambda: bool(status) and status[-1].data[2] == 1.0, timeout,
          "the episode to end", procs)
    last = status[-1].data[0]
    print(f"demo: episode of {int(status[-1].data[1])} samples in "
          f"{time.monotonic() - t0:.1f} s wall")
    _wait(node, executor, lambda: all(b and b[-1].data[0] == last for b in boxes.values()),
          30.0, "the last sample through the bridge", procs)
    _wait(node, executor, lambda: _statuses(diagnostics).get(f"/{BRIDGE}", {}).get("t")
          == str(last), 30.0, "the bridge's diagnostics", procs)
    return {"states": {t: samples_by_time(b) for t, b in boxes.items()},
            "commands": np.array([list(m.data) for m in commands]),
            "bridge": _statuses(diagnostics)[f"/{BRIDGE}"]}


def main(params: Path, out: Path, tolerance: float = TOLERANCE, timeout: float = 600.0,
         figure: Optional[Path] = None) -> int:
    """Run and score one robot file (see the module docstring); the exit code."""
    from pt_core.plotting import plot_joints
    from pt_core.reference import reference_along
    from pt_core.robot import load_robot_file
    try:
        robot = load_robot_file(str(params))
    except ValueError as exc:
        print(f"demo: bad parameter file: {exc}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    print(f"demo: {params.name} -> {out}")
    try:
        run = _run(params, robot, out, timeout)
    except RuntimeError as exc:
        print(f"demo: failed: {exc}", file=sys.stderr)
        return 1
    chains = robot["chains"]
    failures, rows, q, r, tps = [], [], {}, {}, {}
    t = None
    for i, name in enumerate(chains.names):
        c = robot["controllers"][name if not chains.single else ""]
        t, x = run["states"][chains.topic(i, "state")]
        ref, _ = reference_along(c, t)
        r[name] = ref[:, 0] if ref is not None else np.zeros(t.size)
        q[name], tps[name] = x[:, 0], c["tp"]
        k = int(np.searchsorted(t, c["tp"] - 1e-12))
        e = float(abs(x[k, 0] - r[name][k])) if k < t.size else float("nan")
        rows.append((name, float(r[name][k]) if k < t.size else float("nan"),
                     float(x[k, 0]) if k < t.size else float("nan"), e))
        if not e <= tolerance:
            failures.append(f"{name}: |e(tp)| = {e:.3g} > {tolerance:g}")
    guard = run["bridge"].get("guard", "ok")
    if guard != "ok":
        failures.append(f"the divergence guard stopped the robot: {guard}")
    metrics = {"joints": {n: {"target": tg, "q_at_tp": qt, "abs_e_at_tp": e}
                          for n, tg, qt, e in rows},
               "max_abs_command": np.max(np.abs(run["commands"]), axis=0).tolist(),
               "clamped": {k[8:]: int(v) for k, v in run["bridge"].items()
                           if k.startswith("clamped.")}, "guard": guard}
    if robot["sim"]["lockstep"]:
        from pt_mujoco_sim.episode import run_lockstep
        ref = run_lockstep(robot)
        same = all(np.array_equal(run["states"][chains.topic(i, "state")][1][:, 0],
                                  ref.q[:, ref.names.index(n)])
                   for i, n in enumerate(chains.names))
        metrics["equal_to_offline_loop"] = bool(same)
        if not same:
            failures.append("a joint sample differs from pt_mujoco_sim.episode.run_lockstep")
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    cols = np.column_stack([t] + [np.column_stack([q[n], r[n]]) for n in chains.names])
    header = "t," + ",".join(f"q_{n},r_{n}" for n in chains.names)
    np.savetxt(out / "trajectory.csv", cols, delimiter=",", header=header, comments="")
    title = f"{params.stem}: every joint to its target at tp"
    for path in [out / "joints.png"] + ([figure] if figure is not None else []):
        plot_joints(str(path), t, q, r, tps, title)
    print(f"\n{'joint':<8}  {'target':>10}  {'q(tp)':>22}  {'|e(tp)|':>10}  verdict")
    for name, target, qt, e in rows:
        print(f"{name:<8}  {target:>10.4g}  {qt:>22.17g}  {e:>10.3g}  "
              f"{'reached' if e <= tolerance else 'MISSED'}")
    print(f"max |command| {metrics['max_abs_command']}, clamped {metrics['clamped']}, "
          f"guard {guard}" + (f", equal to the offline loop: {metrics['equal_to_offline_loop']}"
                             if "equal_to_offline_loop" in metrics else ""))
    print(f"plots: {out / 'joints.png'}")
    if failures:
        print("demo: failed: " + "; ".join(failures), file=sys.stderr)
        return 1
    return 0

"""The MuJoCo arm over DDS: lockstep steps per second beside the canonical plant's; |e(tp)|
per joint in real time at 200 Hz.

    tools/with_env.sh .venv python benchmarks/bench_robot.py [--seconds 8] [--json] [--quick]

Measured in one run, as a ratio: the two-link arm of ``robot_arm_mujoco.yaml`` (simulator,
bridge with computed torque, two controllers: four processes, two DDS round trips per
sample) and the canonical plant of Example 1 (plant and controller: two processes, one round
trip), both in lockstep with the events executor, from each simulator's own /diagnostics
(``k`` and the stamps of two reports).  Then the arm in real time (``lockstep: false``,
200 Hz wall clock, computed torque): |e| at tp of each joint, the figure a real-time test
cannot assert on a loaded machine.  Needs the workspace built (make build).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from pt_ros_common.services import ready_and_settled
from pt_ros_common.testing import derived_params, executable

from _ros_world import CONFIG, World, lockstep_rate, plant_diagnostics, report
from bench_loop import lockstep


def _arm_file(tmp: Path, **sim) -> Path:
    return derived_params(CONFIG / "robot_arm_mujoco.yaml", tmp / "arm.yaml",
                          **{"/**": {"executor": "events"}},
                          mujoco_sim={"autostart": False, **sim})


def _start_arm(w: World, params: Path) -> dict:
    ros = ["--ros-args", "--params-file", str(params)]
    nodes = {f"controller_{j}": w.start([executable("pt_controller", "controller_node"), *ros,
                                         "-r", f"__ns:=/{j}"], j) for j in ("joint1", "joint2")}
    nodes["bridge"] = w.start([executable("pt_ros2_control_bridge", "bridge_node"), *ros], "b")
    nodes["sim"] = w.start([executable("pt_mujoco_sim", "mujoco_sim_node"), *ros], "s")
    return nodes


def _reset(w: World) -> None:
    from std_srvs.srv import Trigger
    cli = w.node.create_client(Trigger, "/mujoco_sim/reset")
    w.spin_for(35.0, ready_and_settled(cli))
    w.spin_for(2.0)   # the controllers' and bridge's endpoints matched
    fut = cli.call_async(Trigger.Request())
    w.spin_for(30.0, fut.done)


def realtime_arm(rate_hz: float = 200.0) -> dict:
    """One real-time episode of the arm (3 s, tp = 2 s, ``guard.freeze_before`` 0.3 s):
    |e(tp)| per joint, samples.
    """
    import numpy as np
    from std_msgs.msg import Float64MultiArray
    from pt_ros_common.qos import DATA_QOS
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        w = World(tmp)
        try:
            # mu frozen 0.3 s before tp in real time (robot_joint_effort.yaml's reason)
            params = derived_params(_arm_file(tmp), tmp / "arm.yaml",
                                    **{"/**": {"lockstep": False, "rate_hz": rate_hz},
                                       "/**/controller": {"guard.freeze_before": 0.3}})
            got = {j: [] for j in ("joint1", "joint2")}
            for j, box in got.items():
                w.node.create_subscription(Float64MultiArray, f"/{j}/state", box.append,
                                           DATA_QOS)
            _start_arm(w, params)
            _reset(w)
            w.spin_for(5.0)
            out = {}
            for j, target in (("joint1", 0.8), ("joint2", -0.6)):
                t = np.array([m.data[0] for m in got[j]])
                q = np.array([m.data[1] for m in got[j]])
                k = int(np.searchsorted(t, 2.0 - 1e-9))
                out[f"abs_e_at_tp_{j}"] = float(abs(q[k] - target)) if k < t.size else None
                out[f"samples_{j}"] = int(t.size)
            return out
        finally:
            w.close()


def lockstep_arm(seconds: float) -> dict:
    """Steps per second of the lockstep arm (computed torque, both joints)."""
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        w = World(tmp)
        try:
            nodes = _start_arm(w, _arm_file(tmp, duration=1e6))
            diag = plant_diagnostics(w, "/mujoco_sim")
            _reset(w)
            w.spin_for(2.0)   # warm-up
            return lockstep_rate(w, diag, nodes, seconds)
        finally:
            w.close()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=8.0, help="measurement window per case")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true", help="3 s windows")
    a = ap.parse_args(argv)
    sec = 3.0 if a.quick else a.seconds
    out: dict = {"date": time.strftime("%Y-%m-%d %H:%M")}
    out["lockstep_arm_events"] = lockstep_arm(sec)
    out["lockstep_ex1_events"] = lockstep("example1_ntv.yaml", False, sec, "events")
    out["ratio_arm_to_ex1"] = (out["lockstep_arm_events"]["steps_per_s"]
                               / out["lockstep_ex1_events"]["steps_per_s"])
    out["realtime_arm_200hz"] = realtime_arm(200.0)
    report(out, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())

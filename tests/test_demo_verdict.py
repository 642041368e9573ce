"""The demo's own verdict, made to fail by real runs: its exit code is 1 and it says why.

* A setpoint run whose law cannot reach the setpoint (the gain frozen 0.3 s before tp, a
  mis-tuned guard): every recorded control equals pt_core's, and the segment is MISSED.
* A run whose controller is retuned while it runs (``ntv.k`` set over the parameter service,
  as ``ros2 param set`` does): the recorded controls are not those of the file's simulation.

Both run ``python -m pt_bringup.demo`` (what ``make demo`` runs) as a process on the test's
domain, node processes and recorder included.
"""

from __future__ import annotations

import re
import sys

import yaml
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from pt_ros_common.testing import derived_params
from ros_harness import CONFIG, start_process, wait_exit


def _demo(ros, params, name: str):
    return start_process(ros, [sys.executable, "-m", "pt_bringup.demo", "--params-file",
                               params, "--out", ros.tmp / name], name)


def test_a_missed_setpoint_fails_the_demo(ros):
    params = ros.tmp / "missed.yaml"
    params.write_text(yaml.safe_dump({
        "/**": {"ros__parameters": {"order": 3, "system.a": [0.0, 0.0, 0.0],
                                    "system.c": [1.0, 0.0, 0.0], "rate_hz": 1000.0}},
        "/**/plant": {"ros__parameters": {"x0": [0.0, 0.0, 0.0], "duration": 1.5}},
        "/**/controller": {"ros__parameters": {
            "law": "ntv", "feedback": "state", "tp": 1.0, "ntv.r": 1, "ntv.k": 6.0,
            "ntv.k_post": 1.0, "guard.freeze_before": 0.3, "reference.setpoint": 1.0}}}))
    demo = _demo(ros, params, "missed")
    assert wait_exit(ros, demo, 180.0, "the demo") == 1, ros.log(demo)
    log = ros.log(demo)
    assert re.search(r"samples_recorded_vs_pt_core +1501/1501\n", log)  # pt_core's run ...
    assert "MISSED" in log                                    # ... and misses its setpoint
    assert "demo: failed: 1 segment(s) missed the setpoint at the reach time" in log


def test_a_controller_retuned_during_the_run_fails_the_demo(ros):
    params = derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "e1.yaml",
                            plant={"duration": 6.0}, controller={"tp": 5.0})
    status = ros.collect("/plant/status")
    demo = _demo(ros, params, "retuned")
    client = AsyncParameterClient(ros.node, "controller")
    ros.spin_until(client.services_are_ready, 120.0, "the demo's controller")
    ros.spin_until(lambda: len(status) and status[-1].data[0] >= 0.2, 120.0,
                   "the demo's episode at t = 0.2")
    fut = client.set_parameters([Parameter("ntv.k", value=8.0)])
    ros.spin_until(fut.done, 30.0, "the parameter change")
    assert fut.result().results[0].successful
    assert wait_exit(ros, demo, 180.0, "the demo") == 1, ros.log(demo)
    log = ros.log(demo)
    assert re.search(r"samples_recorded_vs_pt_core +6001/6001\n", log)
    assert "demo: failed: the recorded control differs from pt_core's by" in log

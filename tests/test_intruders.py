"""A second publisher on the loop's topics, or a second node of the same name: reported as an
ERROR with the publishers' names, its messages dropped, never integrated
(pt_ros_common/graph.py; docs/RELIABILITY.md, "Intruders").
"""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray

from pt_core.config import ClosedLoopConfig
from pt_core.simulate import simulate_sampled
from ros_harness import (CONFIG, derived_params, kill_process, samples_by_time,
                         spin_for, wait_diagnostics, wait_final)


def _events(values: dict, name: str) -> int:
    return int(values.get(f"events.{name}", "0"))


def test_a_second_controller_is_an_intruder_the_plant_holds_and_the_run_stays_exact(ros):
    params = derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "e1.yaml",
                            plant={"duration": 3.0}, controller={"tp": 2.5})
    state, control = ros.collect("state"), ros.collect("control")
    status, diag = ros.collect("/plant/status"), ros.collect("/diagnostics", DiagnosticArray)
    ros.start("pt_controller", "controller_node", params)
    ros.start("pt_plant_sim", "plant_node", params, ("-p", "autostart:=false"))
    ros.wait_matched([state.sub, control.sub, status.sub, diag.sub])
    ros.call_trigger("/plant/reset")
    ros.spin_until(lambda: len(status) and status[-1].data[0] >= 0.5, 60.0, "t = 0.5")
    # another graph's controller on the same topic: same law, other gain, other node name
    intruder = ros.start("pt_controller", "controller_node", params,
                         ("-r", "__node:=other_controller", "-p", "ntv.k:=9.0"),
                         name="intruder")
    level, message, values = wait_diagnostics(
        ros, diag, "/plant",
        lambda lvl, msg, v: "foreign publisher on /control" in msg and "/other_controller" in msg,
        30.0, "the plant to report the second publisher of control, by name (under load its "
        "endpoint can be discovered before its node's name: the report is then completed)")
    assert level == 2 and "/controller" in message and "/other_controller" in message
    assert "gid" in message and _events(values, "foreign_publisher") == 1
    held = status[-1].data[0]
    spin_for(ros, 2.0)
    assert max(m.data[0] for m in status) <= held + 0.001, "the plant kept integrating"
    _, _, values = wait_diagnostics(
        ros, diag, "/plant", lambda lvl, msg, v: int(v.get("dropped.control:foreign_publisher",
                                                           "0")) > 0, 10.0, "drops counted")
    kill_process(ros, intruder, sig=2)   # SIGINT: it leaves the graph at once
    ros.spin_until(lambda: status[-1].data[2] == 1.0, 120.0, "the episode to finish")
    wait_final(ros, [state, control], 3.0)
    # not one foreign control was integrated: the run is pt_core's, bit for bit
    ref = simulate_sampled(ClosedLoopConfig.from_file(str(params)))
    t, x = samples_by_time(state)
    np.testing.assert_array_equal(t, ref.t)
    np.testing.assert_array_equal(x, ref.x)
    # the episode may end before the next 1 Hz report: wait for the one with the event
    _, _, v = wait_diagnostics(ros, diag, "/plant",
                               lambda lvl, msg, v: _events(v, "foreign_publisher_gone") > 0,
                               10.0, "the report that the intruder has gone")
    assert _events(v, "foreign_publisher_gone") == 1


def test_a_second_node_with_the_same_name_is_reported(ros):
    params = CONFIG / "example1_ntv.yaml"
    diag = ros.collect("/diagnostics", DiagnosticArray)
    ros.start("pt_controller", "controller_node", params)
    ros.wait_matched([diag.sub])
    ros.start("pt_controller", "controller_node", params, name="twin")
    _, message, values = wait_diagnostics(
        ros, diag, "/controller", lambda lvl, msg, v: _events(v, "duplicate_node_name") > 0,
        30.0, "the duplicate name to be reported")
    assert "2 nodes named /controller on this domain" in message

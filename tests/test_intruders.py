"""A second publisher on the loop's topics, or a second node of the same name: reported as an
ERROR with the publishers' names, its messages dropped, never integrated
(pt_ros_common/graph.py; docs/RELIABILITY.md, "Intruders").
"""

from __future__ import annotations

import signal

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition

from pt_core.config import ClosedLoopConfig
from pt_core.simulate import simulate_sampled
from pt_ros_common.testing import derived_params, samples_by_time
from ros_harness import CONFIG, kill_process, send_signal, wait_diagnostics, wait_final


def _events(values: dict, name: str) -> int:
    return int(values.get(f"events.{name}", "0"))


def _dropped_foreign(values: dict) -> int:
    return int(values.get("dropped.control:foreign_publisher", "0"))


def test_a_second_controller_is_an_intruder_the_plant_holds_and_the_run_stays_exact(ros):
    """Another graph's controller (same law, other gain, other name) joins mid-episode.

    Every step waits on an event, none on time: the intruder's process is up (managed,
    unconfigured: no publisher yet) before the episode; the loop is paused (SIGSTOP of the
    controller: the lockstep plant re-sends its sample) before the intruder is activated, so
    the only controls the plant gets while paused are the intruder's; it leaves through
    deactivate, and only once the plant has dropped two of the legitimate controller's
    controls after that (its last message is processed), so none of it can be taken when the
    publisher count drops back.
    """
    params = derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "e1.yaml",
                            plant={"duration": 3.0, "lockstep_timeout": 0.05},
                            controller={"tp": 2.5})
    state, control = ros.collect("state"), ros.collect("control")
    status, diag = ros.collect("/plant/status"), ros.collect("/diagnostics", DiagnosticArray)
    controller = ros.start("pt_controller", "controller_node", params)
    ros.start("pt_plant_sim", "plant_node", params, ("-p", "autostart:=false"))
    intruder = ros.start("pt_controller", "controller_node", params,
                         ("-r", "__node:=other_controller", "-p", "ntv.k:=9.0",
                          "-p", "managed:=true"), name="intruder")
    ros.wait_matched([state.sub, control.sub, status.sub, diag.sub])
    ros.spin_until(lambda: "other_controller" in ros.node.get_node_names(), 60.0,
                   "the intruder's node on the graph")
    ros.call_trigger("/plant/reset")
    ros.spin_until(lambda: len(status) and status[-1].data[0] >= 0.5, 60.0, "t = 0.5")
    send_signal(controller, signal.SIGSTOP)
    # the plant waits for the control of its sample: it re-sends it (the same t twice)
    n0 = len(status)
    ros.spin_until(lambda: len(status) > n0 + 1 and status[-1].data[0] == status[-2].data[0],
                   60.0, "the plant to re-send its sample (the loop paused)")
    ros.transition("/other_controller", Transition.TRANSITION_CONFIGURE)
    ros.transition("/other_controller", Transition.TRANSITION_ACTIVATE)
    level, message, values = wait_diagnostics(
        ros, diag, "/plant",
        lambda lvl, msg, v: "foreign publisher on /control" in msg and "/other_controller" in msg
        and _dropped_foreign(v) > 0, 60.0,
        "the plant to drop the intruder's controls and report it by name")
    assert level == 2 and "/controller" in message and "/other_controller" in message
    assert "gid" in message and _events(values, "foreign_publisher") == 1
    n_held, held = len(status), status[-1].data[0]
    send_signal(controller, signal.SIGCONT)
    # the intruder leaves quietly: deactivated, then two more drops (the legitimate
    # controller's answers to re-sent samples) show the plant is past its last message
    ros.transition("/other_controller", Transition.TRANSITION_DEACTIVATE)
    _, _, v = wait_diagnostics(ros, diag, "/plant", lambda lvl, msg, v: True, 10.0,
                               "a report after the deactivation", skip=len(diag))
    after = _dropped_foreign(v)
    wait_diagnostics(ros, diag, "/plant", lambda lvl, msg, v: _dropped_foreign(v) >= after + 2,
                     30.0, "two more dropped controls")
    assert {m.data[0] for m in status[n_held - 1:]} == {held}, \
        "the plant integrated while intruded"
    kill_process(ros, intruder, sig=signal.SIGINT)   # it leaves the graph at once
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

"""Real-time controller, bad input to the latency compensation (issue 12): a duplicated,
out-of-order or late input and a jump of the sample clock get no prediction for that sample,
are counted on /diagnostics by cause, and no control is ever non-finite.  The probe plays
the plant.
"""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import Float64MultiArray

from pt_ros_common.messages import make_array
from pt_ros_common.qos import DATA_QOS
from pt_ros_common.testing import derived_params
from ros_harness import CONFIG, spin_for, wait_diagnostics

LABELS = ["t", "x1", "x2", "x3"]


def test_bad_inputs_fall_back_without_prediction_and_are_counted(ros):
    params = derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "rt.yaml",
                            **{"/**": {"lockstep": False}},
                            # settle 1: every on-time sample is predicted (the probe plays a
                            # plant without applied_control: the delay from the arrivals)
                            controller={"input_timeout": 0.0, "latency.settle": 1,
                                        "latency.compensation": "model"})
    control = ros.collect("control")
    diag = ros.collect("/diagnostics", DiagnosticArray)
    ros.start("pt_controller", "controller_node", params)
    pub = ros.node.create_publisher(Float64MultiArray, "state", DATA_QOS)
    ros.spin_until(lambda: pub.get_subscription_count() > 0
                   and control.sub.get_publisher_count() > 0, 30.0, "the controller")
    spin_for(ros, 1.0)

    def send(t: float, x=(-1.0, 0.0, 1.0), pause: float = 0.001) -> None:
        pub.publish(make_array(t, list(x), LABELS))
        time.sleep(pause)
        spin_for(ros, 0.0)

    for k in range(20):                       # on time: predicted
        send(k * 1e-3, pause=0.05 if k == 19 else 0.001)   # 19: taken before its duplicate
    # in real time an input keeps only the newest sample: the bad ones get time to be taken
    send(19e-3, pause=0.05)                   # duplicate
    send(10e-3, pause=0.05)                   # out of order: dropped before the law
    send(0.5, pause=0.05)                     # the sample clock jumps
    send(0.501, pause=0.05)                   # on the new phase
    send(0.502, pause=0.05)                   # 50 ms (50 periods) late: no prediction
    send(0.503, x=(1e150, -1e150, 1e150))     # finite but absurd: the law copes or says 0
    # the first 20 may collapse in the newest-only queue under load (a CI run got 23 of 24
    # controls): wait for the controls of the samples that each had 50 ms to be taken
    last = {0.5, 0.501, 0.502, 0.503}
    ros.spin_until(lambda: last <= {m.data[0] for m in control}, 20.0,
                   f"the controls of the samples t = {sorted(last)}")
    _, _, v = wait_diagnostics(
        ros, diag, "/controller",
        lambda lvl, msg, v: int(v.get("events.no_prediction.late", 0)) >= 1
        and "dropped.state:time_backwards" in v, 20.0,
        "the controller's no-prediction counts")
    assert int(v["events.no_prediction.duplicate"]) == 1
    assert int(v["events.no_prediction.clock_jump"]) == 1
    assert int(v["events.no_prediction.late"]) >= 1
    assert int(v["dropped.state:time_backwards"]) == 1
    # the probe's own publishing falls behind 1 ms on a loaded machine, so some of the first
    # 20 are rightly late (measured 10 of 20 predicted at load 6); some are predicted
    assert int(v["prediction.samples"]) >= 1
    assert all(math.isfinite(m.data[1]) for m in control)

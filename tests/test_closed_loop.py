"""Closed loops of the paper's examples as real node processes over DDS (issue: ROS nodes)."""

from __future__ import annotations

import numpy as np

from pt_core.config import ClosedLoopConfig
from pt_core.simulate import simulate_sampled
from ros_harness import CONFIG


def _done(status: list) -> bool:
    return bool(status) and status[-1].data[2] == 1.0


def _run_lockstep(ros, example: str, with_observer: bool = False, timeout: float = 120.0):
    params = CONFIG / f"{example}.yaml"
    state = ros.collect("state")
    control = ros.collect("control")
    estimate = ros.collect("state_estimate") if with_observer else None
    status = ros.collect("/plant/status")
    ros.start("pt_controller", "controller_node", params)
    if with_observer:
        ros.start("pt_observer", "observer_node", params)
    ros.start("pt_plant_sim", "plant_node", params, ("-p", "autostart:=false"))
    ros.wait_matched([b.sub for b in (state, control, status, estimate) if b is not None])
    ros.call_trigger("/plant/reset")
    ros.spin_until(lambda: _done(status), timeout, f"{example} episode to finish")
    ros.spin_until(lambda: len(control) and control[-1].data[0] == state[-1].data[0], 10.0,
                   "the last control")
    return params, state, control, estimate


def _by_time(msgs: list) -> tuple[np.ndarray, np.ndarray]:
    """Unique samples by time (lockstep retransmissions carry identical values)."""
    seen: dict[float, list[float]] = {}
    for m in msgs:
        seen.setdefault(m.data[0], list(m.data[1:]))
    t = np.array(sorted(seen))
    return t, np.array([seen[k] for k in t])


def test_example1_lockstep_matches_pt_core(ros):
    params, state, control, _ = _run_lockstep(ros, "example1_ntv")
    t, x = _by_time(state)
    tu, u = _by_time(control)
    ref = simulate_sampled(ClosedLoopConfig.from_file(str(params)))
    assert np.array_equal(t, ref.t) and np.array_equal(tu, ref.t)
    np.testing.assert_allclose(u[:, 0], ref.u, rtol=1e-12, atol=0)
    np.testing.assert_allclose(x, ref.x, rtol=1e-12, atol=1e-300)
    i = np.nonzero(t < 6.0)[0][-1]
    assert np.linalg.norm(x[i]) < 1e-6
    assert np.all(np.isfinite(u)) and np.max(np.abs(u)) < 2.0

"""``pt_composed``: plant, observer and controller as nodes of one process (issue 12)."""

from __future__ import annotations

import numpy as np

from pt_core.config import ClosedLoopConfig
from pt_core.simulate import simulate_sampled
from pt_ros_common.testing import derived_params, samples_by_time
from ros_harness import CONFIG, wait_final


def _equal_to_pt_core(msgs, ref_t, ref_v, what: str) -> None:
    """Every received sample equals pt_core's bit for bit; the probe (a passive extra
    subscriber on a loaded machine) must have seen 99.5 % of them.
    """
    t, v = samples_by_time(msgs)
    idx = np.searchsorted(ref_t, t)
    assert np.all(idx < ref_t.size) and np.array_equal(ref_t[idx], t), f"{what}: foreign times"
    assert t.size >= 0.995 * ref_t.size, f"{what}: only {t.size} of {ref_t.size} samples seen"
    want = ref_v[idx].reshape(v.shape)
    bad = np.nonzero(np.any(v != want, axis=1))[0]
    assert bad.size == 0, f"{what}: {bad.size} samples differ, first at t = {t[bad[0]]}"


def _lockstep_one_process(ros, example: str, with_observer: bool) -> None:
    params = derived_params(CONFIG / f"{example}.yaml", ros.tmp / "p.yaml",
                            plant={"autostart": False, "duration": 1.0})
    boxes = {"state": ros.collect("state"), "control": ros.collect("control")}
    if with_observer:
        boxes["state_estimate"] = ros.collect("state_estimate")
    status = ros.collect("/plant/status")
    p = ros.start("pt_bringup", "pt_composed", params)
    ros.wait_matched([b.sub for b in (*boxes.values(), status)])
    ros.call_trigger("/plant/reset")
    ros.spin_until(lambda: bool(status) and status[-1].data[2] == 1.0, 120.0,
                   f"{example} episode to finish")
    wait_final(ros, list(boxes.values()), status[-1].data[0])
    assert p.poll() is None, ros.log(p)
    ref = simulate_sampled(ClosedLoopConfig.from_file(str(params)))
    _equal_to_pt_core(boxes["state"], ref.t, ref.x, "state")
    _equal_to_pt_core(boxes["control"], ref.t, ref.u, "control")
    if with_observer:
        _equal_to_pt_core(boxes["state_estimate"], ref.t, ref.xhat, "state_estimate")
    assert "observer" in ros.log(p) if with_observer else "observer" not in ros.log(p)


def test_one_process_lockstep_example1_equals_pt_core(ros):
    _lockstep_one_process(ros, "example1_ntv", with_observer=False)


def test_one_process_lockstep_example2_with_observer_equals_pt_core(ros):
    _lockstep_one_process(ros, "example2_output_feedback", with_observer=True)

"""Golden bags of the paper's examples (tests/data/), replayed into fresh node processes.

The bags were recorded by ``tools/make_golden_bags.py`` (``make golden``; see its docstring
and ``tests/golden.py``) with the project's ``record_node`` from lockstep runs of the real
nodes, each with the parameter file stored next to it. A fresh node started from the
install tree with that file, fed the recorded inputs in lockstep, must reproduce the
recorded outputs to 1e-12 relative, sample by sample; a change in any law shows up as a
readable diff (first diverging sample). The Example 3 bag is also compared with a fresh
pt_core simulation of its file, on which the paper's claims are checked. Regenerate the bags
only for an intended change of behaviour.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import yaml

from golden import GOLDEN, Golden, assert_samples_equal, samples_of_bag
from pt_ros_common.testing import derived_params, executable, samples_by_time
from ros_harness import start_process, wait_exit

G1, G2, G3 = GOLDEN["1"], GOLDEN["2"], GOLDEN["3"]
MAX_BAG_BYTES = 400 * 1024


def _section(g: Golden, node: str) -> dict:
    return yaml.safe_load(g.params.read_text())[node]["ros__parameters"]


# ------------------------------------------------------------------ the golden files


@pytest.mark.parametrize("key", sorted(GOLDEN))
def test_golden_bag_is_a_valid_jazzy_bag(key):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from pt_bag.bag_io import FLOAT64_MULTI_ARRAY, bag_topics, jazzy_typestore, read_metadata
    from pt_core.config import ClosedLoopConfig

    g = GOLDEN[key]
    cfg = ClosedLoopConfig.from_file(str(g.params))      # the golden yaml is a valid file
    assert cfg.uses_observer == g.uses_observer
    files = sorted(p.name for p in g.bag.iterdir())
    assert files == sorted(["metadata.yaml", f"{g.name}.mcap"])
    assert sum(p.stat().st_size for p in g.bag.iterdir()) < MAX_BAG_BYTES
    meta = read_metadata(g.bag)
    assert meta["version"] == 9 and meta["ros_distro"] == "jazzy"
    assert meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == [f"{g.name}.mcap"]
    # recorded before record_node moved into pt_bag; new recordings say pt_bag.record_node
    assert meta["custom_data"]["recorder"] == "pt_bringup.record_node"
    assert meta["custom_data"]["golden_params"] == g.params.name
    names = ["/" + t for t in g.topics]
    counts = {e["topic_metadata"]["name"]: e["message_count"]
              for e in meta["topics_with_message_count"]}
    assert sorted(counts) == sorted(names)
    assert meta["message_count"] == sum(counts.values())
    rihs = jazzy_typestore().hash_rihs01(FLOAT64_MULTI_ARRAY)
    for e in meta["topics_with_message_count"]:
        md = e["topic_metadata"]
        assert md["type"] == FLOAT64_MULTI_ARRAY and md["type_description_hash"] == rihs
        assert md["offered_qos_profiles"][0]["reliability"] == "reliable"

    # reader 1 (rosbags): counts, one message per sample, the expected sample grid
    assert {k: v[1] for k, v in bag_topics(g.bag).items()} == counts
    duration = _section(g, "plant")["duration"]
    rate = _section(g, "/**")["rate_hz"]
    n = int(round(duration * rate)) // g.every + 1
    for topic in g.topics:
        t, v, _ = samples_of_bag(g.bag, topic)
        assert counts["/" + topic] == t.size == n        # no duplicates, nothing lost
        np.testing.assert_allclose(t, np.arange(n) * g.every / rate, rtol=0, atol=1e-12)
        assert np.all(np.isfinite(v))

    # reader 2 (mcap + mcap_ros2): counts, embedded rosbag2 metadata
    with open(g.bag / f"{g.name}.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        seen: dict[str, int] = {}
        for schema, channel, _, decoded in reader.iter_decoded_messages():
            assert schema.name == FLOAT64_MULTI_ARRAY and channel.message_encoding == "cdr"
            assert len(decoded.data) >= 2
            seen[channel.topic] = seen.get(channel.topic, 0) + 1
        assert seen == counts
        f.seek(0)
        records = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    # the copy of metadata.yaml inside the mcap file; its ros_distro is "rosbags" in bags of
    # the public-API writer (pt_bag.bag_writer's docstring), "jazzy" in the stored golden bags
    embedded = yaml.safe_load(records["rosbag2"]["serialized_metadata"])
    assert embedded["ros_distro"] in ("jazzy", "rosbags")
    assert {**embedded, "ros_distro": "jazzy"} == meta


# -------------------------------------------------------------------------- replays


def _spin_fast(ros, cond, timeout: float) -> bool:
    """Spin the probe until ``cond()`` (checked after every callback) or ``timeout`` s."""
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            return False
        for p in ros.procs:
            assert p.poll() is None, f"{p.args[0]} exited with {p.returncode}:\n{ros.log(p)}"
        ros.executor.spin_once(timeout_sec=0.01)
    return True


def _replay_example1(ros, params):
    """pt-replay the golden ``state`` of Example 1 into a fresh controller (lockstep)."""
    control = ros.collect("control")
    ros.start("pt_controller", "controller_node", params)
    ros.wait_matched([control.sub])
    n = samples_of_bag(G1.bag, "state")[0].size
    rep = start_process(ros, [executable("pt_bag", "pt-replay"), G1.bag, "--topics",
                              "state", "--lockstep-with", "control", "--delay", "1.0"], "pt-replay")
    rc = wait_exit(ros, rep, 60.0, "pt-replay")
    assert rc == 0, ros.log(rep)
    assert f"/state={n} in {n} steps, {n} answers on /control" in ros.log(rep), ros.log(rep)
    ros.spin_until(lambda: len(control) >= n, 10.0, "every replayed control")
    return samples_by_time(control, strict=True)


def test_example1_controller_reproduces_golden_control(ros):
    rec_t, rec_u, labels = samples_of_bag(G1.bag, "control")
    t, u = _replay_example1(ros, G1.params)
    assert t.size == rec_t.size == 1001
    assert_samples_equal(rec_t, rec_u, t, u, rtol=1e-12, what="control", labels=labels)


def test_changed_gain_breaks_example1_with_a_readable_diff(ros):
    params = derived_params(G1.params, ros.tmp / "k65.yaml", controller={"ntv.k": 6.5})
    rec_t, rec_u, labels = samples_of_bag(G1.bag, "control")
    t, u = _replay_example1(ros, params)
    with pytest.raises(AssertionError) as info:
        assert_samples_equal(rec_t, rec_u, t, u, rtol=1e-12, what="control", labels=labels)
    msg = str(info.value)
    print(msg)  # what a broken law looks like (pytest -rP)
    # the first diverging sample, computed independently of the comparison
    replayed = u[np.searchsorted(t, rec_t), 0]
    rel = np.abs(replayed - rec_u[:, 0]) / np.abs(rec_u[:, 0])
    i = int(np.nonzero(rel > 1e-12)[0][0])
    assert i == 0  # k enters u from the first sample on
    assert f"control differs from the recording at sample index {i} of {rec_t.size}" in msg
    assert f"(t = {float(rec_t[i])!r} s)" in msg and "field u" in msg
    assert f"recorded {float(rec_u[i, 0])!r}, replayed {float(replayed[i])!r}" in msg
    assert f"relative difference {rel[i]:.3e} > 1e-12" in msg
    assert rel[i] > 1e-3                                     # a real change, not round-off


def test_example2_observer_reproduces_golden_estimate(ros):
    """Recorded output and control, in sample order, into a fresh observer (lockstep)."""
    from pt_bag.bag_io import FLOAT64_MULTI_ARRAY, iter_raw, jazzy_typestore
    from pt_ros_common.qos import DATA_QOS
    from std_msgs.msg import Float64MultiArray

    store = jazzy_typestore()
    raw: dict[str, dict[float, bytes]] = {"/output": {}, "/control": {}}
    for conn, _, data in iter_raw(G2.bag, ["output", "control"]):
        t = float(store.deserialize_cdr(data, FLOAT64_MULTI_ARRAY).data[0])
        raw[conn.topic].setdefault(t, data)
    times = sorted(raw["/output"])
    assert times == sorted(raw["/control"]) and len(times) == 1201

    estimate = ros.collect("state_estimate")
    ros.start("pt_observer", "observer_node", G2.params)
    pubs = {topic: ros.node.create_publisher(Float64MultiArray, topic, DATA_QOS)
            for topic in raw}
    ros.wait_matched([estimate.sub])
    ros.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs.values()), 30.0,
                   "the observer to subscribe to output and control")
    end = time.monotonic() + 0.5         # discovery completes on the observer's side too
    while time.monotonic() < end:
        ros.executor.spin_once(timeout_sec=0.05)
    for k, t in enumerate(times):
        for _ in range(5):  # like the plant: re-send a sample nobody answered
            if k:
                pubs["/control"].publish(raw["/control"][times[k - 1]])  # u_{k-1} first
            pubs["/output"].publish(raw["/output"][t])                   # then y_k
            if _spin_fast(ros, lambda: bool(estimate) and estimate[-1].data[0] == t, 1.0):
                break
        else:
            raise AssertionError(f"no estimate of sample {k} (t = {t}) after 5 tries:\n"
                                 + "\n".join(ros.log(p)[-2000:] for p in ros.procs))
    rec_t, rec_xhat, labels = samples_of_bag(G2.bag, "state_estimate")
    t, xhat = samples_by_time(estimate, strict=True)
    assert_samples_equal(rec_t, rec_xhat, t, xhat, rtol=1e-12, what="state_estimate",
                         labels=labels)


# ------------------------------------------- the paper's claims, bag against pt_core


def test_example3_bag_is_pt_core_s_simulation_and_shows_the_paper_s_claims():
    """The golden Example 3 bag against a fresh :func:`simulate_sampled` of its own
    parameter file (the nodes run the same calls, so sample for sample to round-off), and
    Theorem 3's claims on that fresh full-rate run: converged at tp, held at the origin
    after tp by a control whose running mean is -F against the persistent disturbance.
    """
    from pt_core.config import ClosedLoopConfig
    from pt_core.simulate import last_sample_before, simulate_sampled

    cfg = ClosedLoopConfig.from_file(str(G3.params))
    assert cfg.plant["disturbance.type"] == "example3"   # F = 0.03 x1 + 0.01 sin x2 + 0.02 sin 2t
    fresh = simulate_sampled(cfg)
    t_bag, x_bag, labels = samples_of_bag(G3.bag, "state")
    tu_bag, u_bag, ulabels = samples_of_bag(G3.bag, "control")
    assert t_bag.size == tu_bag.size == fresh.t.size // G3.every + 1 == 801
    keep = np.isin(fresh.t, t_bag)
    assert_samples_equal(t_bag, x_bag, fresh.t[keep], fresh.x[keep], rtol=1e-12,
                         what="state", labels=labels)           # measured: identical
    assert_samples_equal(tu_bag, u_bag, fresh.t[keep], fresh.u[keep], rtol=1e-12,
                         what="control", labels=ulabels)        # measured: identical

    tp = cfg.controller["tp"]
    t, x, u = fresh.t, fresh.x, fresh.u
    assert t[-1] >= 3 * tp
    norm = np.linalg.norm(x, axis=1)
    assert norm[0] == pytest.approx(math.sqrt(2.0))             # x0 = [1, -1]
    i = last_sample_before(t, tp)
    assert t[i] == pytest.approx(tp - 1e-3)
    assert norm[i] < 3e-5 * norm[0]                             # measured 4.3e-6 * norm[0]
    after = t >= tp
    assert np.max(norm[after]) < 1e-4 * norm[0]                 # measured 3.4e-5 * norm[0]
    # ... held there by a control working against F: its running mean is -F(0, t)
    assert np.max(np.abs(u[after])) > 5e-3                      # measured 0.030
    w = 25
    mean_u = np.convolve(u[after], np.ones(w) / w, mode="valid")
    t_mid = t[after][w // 2: w // 2 + mean_u.size]
    assert np.max(np.abs(mean_u + 0.02 * np.sin(2 * t_mid))) < 5e-3   # measured 2.4e-3
    assert np.corrcoef(mean_u, -0.02 * np.sin(2 * t_mid))[0, 1] > 0.99  # measured 0.9976
    assert np.all(np.isfinite(u)) and np.all(np.isfinite(x))
    assert np.max(np.abs(u)) < 1.0                              # bounded: measured 0.865
    assert np.max(np.abs(u[after])) < 0.05                      # ~ dbar after tp: measured 0.030


# ------------------------------------------------------------- the comparison itself


def test_assert_samples_equal_messages():
    t = np.array([0.0, 0.5, 1.0, 1.5])
    v = np.array([[1.0, -2.0], [0.5, 0.25], [0.0, 1e-300], [3.0, 4.0]])
    assert_samples_equal(t, v, t[::-1], v[::-1] * (1 + 1e-13), labels=["x1", "x2"])
    bad = v.copy()
    bad[2, 1] = 2e-300
    bad[3, 0] = 3.5
    with pytest.raises(AssertionError, match=r"sample index 2 of 4 \(t = 1.0 s\), field x2: "
                       r"recorded 1e-300, replayed 2e-300, relative difference 1.000e\+00 > "
                       r"1e-12; 2 of 4 samples differ"):
        assert_samples_equal(t, v, t, bad, labels=["x1", "x2"])
    nan = v.copy()
    nan[1, 0] = math.nan
    with pytest.raises(AssertionError, match=r"sample index 1 .* replayed nan"):
        assert_samples_equal(t, v, t, nan)
    with pytest.raises(AssertionError, match=r"1 of 4 recorded samples were not replayed; "
                       r"first missing: index 1, t = 0.5"):
        assert_samples_equal(t, v, t[[0, 2, 3]], v[[0, 2, 3]])
    with pytest.raises(AssertionError, match="times the recording lacks: 2.0"):
        assert_samples_equal(t, v, np.append(t, 2.0), np.vstack([v, v[:1]]))

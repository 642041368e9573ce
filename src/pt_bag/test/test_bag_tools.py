"""Tests of the bag tools with real ROS 2 processes (rclpy + Fast DDS).

Every ROS test runs its processes on a ``ROS_DOMAIN_ID`` reserved for it (pt_ros_common.domain),
with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and ``ROS_HOME`` in the
test's temp dir. Processes are started in their own session; teardown sends
SIGINT to each one's process group, then SIGKILL after a timeout -- only to
the processes started here.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import pytest
from ruamel.yaml import YAML

from pt_bag import bag_io, bag_writer
from pt_bag.bag_io import (
    CLOCK,
    DIAGNOSTIC_ARRAY,
    FLOAT64_MULTI_ARRAY,
    read_array,
    read_metadata,
)
from pt_bag.bag_writer import BagWriter, make_qos

HERE = Path(__file__).resolve().parent
SRC = HERE.parent.parent
PUBLISHER = HERE / "_publisher.py"
SUBSCRIBER = HERE / "_subscriber.py"

QOS_KEYS = {
    "history", "depth", "reliability", "durability", "deadline", "lifespan",
    "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions",
}


# ------------------------------------------------------------------ fixtures


@pytest.fixture
def ros_env(tmp_path: Path):
    """Environment of this test's ROS processes (a reserved domain of its own)."""
    from pt_ros_common.domain import reserve_domain
    reservation = reserve_domain()
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(reservation.domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_HOME"] = str(tmp_path / "ros_home")
    env["PYTHONUNBUFFERED"] = "1"
    yield env
    reservation.release()


class Procs:
    """Start processes in their own session and end exactly those."""

    def __init__(self, env: dict[str, str], cwd: Path) -> None:
        self.env = env
        self.cwd = cwd
        self.started: list[subprocess.Popen] = []

    def start(self, *args: str | Path) -> subprocess.Popen:
        proc = subprocess.Popen(
            [sys.executable, *map(str, args)], env=self.env, cwd=self.cwd,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            start_new_session=True,
        )
        self.started.append(proc)
        return proc

    def module(self, name: str, *args: str | Path) -> subprocess.Popen:
        return self.start("-m", name, *args)

    @staticmethod
    def finish(proc: subprocess.Popen, timeout: float = 25.0) -> tuple[int, str, str]:
        """Wait for a process that ends by itself; return ``(rc, stdout, stderr)``."""
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            Procs.stop(proc)
            out, err = proc.communicate()
            pytest.fail(f"process {proc.args} did not finish in {timeout} s:\n{out}\n{err}")
        return proc.returncode, out, err

    @staticmethod
    def stop(proc: subprocess.Popen, timeout: float = 10.0) -> tuple[int, str, str]:
        """SIGINT the process group, SIGKILL it after ``timeout``."""
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            out, err = proc.communicate()
        return proc.returncode, out, err

    def cleanup(self) -> None:
        for proc in self.started:
            if proc.poll() is None:
                self.stop(proc, timeout=5.0)


@pytest.fixture
def procs(ros_env: dict[str, str], tmp_path: Path) -> Iterator[Procs]:
    p = Procs(ros_env, tmp_path)
    yield p
    p.cleanup()


def play_seconds(summary: str) -> float:
    """Return the playing time from a pt-replay summary line."""
    return float(summary.strip().splitlines()[-1].rsplit("(", 1)[1].split()[0])


def last_json(stdout: str) -> dict[str, Any]:
    """Return the last JSON line of a helper's stdout."""
    lines = [ln for ln in stdout.splitlines() if ln.startswith("{")]
    assert lines, f"no JSON in output: {stdout!r}"
    return json.loads(lines[-1])


# ------------------------------------------------------------------- helpers


def sample_t(i: int, rate: float = 1000.0) -> float:
    """Sample time of sample ``i`` exactly as the publishers compute it."""
    return i * (1.0 / rate)


def expected_values(topic: str, i: int, n: int) -> list[float]:
    """Mirror of ``_publisher.values_of``."""
    sign = -1.0 if topic.endswith("control") else 1.0
    return [sign * (10.0 * i + k) for k in range(1, n + 1)]


def write_synthetic_bag(path: Path, n: int = 1000, rate: float = 1000.0,
                        storage: str = "mcap", extras: bool = False) -> None:
    """Write a bag without ROS: ``/state`` (3 values) and ``/control`` at ``rate``.

    Sample ``i`` has receive stamp ``1e9 + i / rate`` s and the publisher's
    values; with ``extras`` also ``/state_estimate``, a ``/controller/status``
    carrying ``tp`` and ``T``, ``/clock`` and ``/diagnostics``.
    """
    store = bag_io.jazzy_typestore()
    T = store.types
    F = T["std_msgs/msg/Float64MultiArray"]
    L = T["std_msgs/msg/MultiArrayLayout"]
    D = T["std_msgs/msg/MultiArrayDimension"]
    Time = T["builtin_interfaces/msg/Time"]

    def arr(t: float, vals: list[float], labels: list[str]) -> Any:
        data = np.array([t, *vals], dtype=float)
        dim = D(label=",".join(labels), size=len(data), stride=len(data))
        return F(layout=L(dim=[dim], data_offset=0), data=data)

    dt = 1.0 / rate
    with BagWriter(path, storage=storage) as bag:
        bag.add_topic("/state", FLOAT64_MULTI_ARRAY, [make_qos()])
        bag.add_topic("/control", FLOAT64_MULTI_ARRAY, [make_qos()])
        if extras:
            bag.add_topic("/state_estimate", FLOAT64_MULTI_ARRAY, [make_qos()])
            bag.add_topic("/controller/status", FLOAT64_MULTI_ARRAY, [make_qos()])
            bag.add_topic("/clock", CLOCK, [make_qos("best_effort")])
            bag.add_topic("/diagnostics", DIAGNOSTIC_ARRAY, [make_qos()])
        for i in range(n):
            t = i * dt
            ns = 1_000_000_000 + round(i * dt * 1e9)
            bag.write_message("/state", ns, arr(t, expected_values("state", i, 3),
                                                ["t", "x1", "x2", "x3"]))
            bag.write_message("/control", ns + 1000, arr(t, expected_values("control", i, 1),
                                                         ["t", "u"]))
            if extras:
                x = expected_values("state", i, 3)
                bag.write_message("/state_estimate", ns + 2000,
                                  arr(t, [v + np.exp(-t) for v in x], ["t", "xhat1", "xhat2",
                                                                       "xhat3"]))
                if i % 100 == 0:
                    bag.write_message("/controller/status", ns + 3000,
                                      arr(t, [1.0, 0.6, 0.8], ["t", "phase", "tp", "T"]))
                sec, nsec = divmod(round(t * 1e9), 1_000_000_000)
                bag.write_message("/clock", ns, T["rosgraph_msgs/msg/Clock"](
                    clock=Time(sec=sec, nanosec=nsec)))
        if extras:
            KV = T["diagnostic_msgs/msg/KeyValue"]
            DS = T["diagnostic_msgs/msg/DiagnosticStatus"]
            status = DS(level=1, name="plant", message="late", hardware_id="sim",
                        values=[KV(key="rate", value="1000")])
            header = T["std_msgs/msg/Header"](stamp=Time(sec=1, nanosec=5), frame_id="")
            bag.write_message("/diagnostics", 1_500_000_000, T[DIAGNOSTIC_ARRAY](
                header=header, status=[status]))


def record(procs: Procs, bag: Path, count: int, *extra: str,
           topics: tuple[str, ...] = ("state:3", "control:1")) -> tuple[dict, str, Any]:
    """Record ``count`` samples of the test publisher; return (publisher info, summary)."""
    rec = procs.module("pt_bag.record_node", "--out", bag, *extra)
    pub_args = [a for spec in topics for a in ("--topic", spec)]
    pub = procs.start(PUBLISHER, *pub_args, "--count", str(count), "--rate", "1000")
    rc, out, err = procs.finish(pub, timeout=30)
    assert rc == 0, f"publisher failed: {out}\n{err}"
    info = last_json(out)
    time.sleep(0.3)
    rc, out, err = procs.stop(rec)
    assert rc == 0, f"recorder failed ({rc}): {out}\n{err}"
    return info, out.strip().splitlines()[-1], err


# --------------------------------------------------------------------- tests


def test_record_mcap_no_loss_metadata_and_both_readers(procs: Procs, tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    n = 2000
    info, summary, _ = record(procs, bag, n, "--topics", "state", "control", "/clock")
    assert "/state=2000" in summary and "/control=2000" in summary, summary
    assert "never published: /clock" in summary

    # metadata.yaml as Jazzy writes it
    meta = read_metadata(bag)
    assert meta["version"] == 9
    assert meta["ros_distro"] == "jazzy"
    assert meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == ["bag.mcap"]
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert set(topics) == {"/state", "/control"}
    for name, entry in topics.items():
        md = entry["topic_metadata"]
        assert entry["message_count"] == info["sent"][name] == n  # no loss at 1 kHz
        assert md["type"] == FLOAT64_MULTI_ARRAY
        assert md["type_description_hash"] == info["type_hash"][name]
        assert md["type_description_hash"].startswith("RIHS01_")
        qos = md["offered_qos_profiles"]
        assert isinstance(qos, list) and len(qos) == 1 and set(qos[0]) == QOS_KEYS
        assert qos[0]["reliability"] == "reliable" and qos[0]["durability"] == "volatile"
        assert qos[0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    assert meta["message_count"] == 2 * n

    # rosbags reader: exact values, order, timestamps
    stamps = []
    for name, nvals in (("/state", 3), ("/control", 1)):
        arr = read_array(bag, name)
        assert len(arr) == n
        assert arr.labels == (["t", "x1", "x2", "x3"] if nvals == 3 else ["t", "u"])
        expected = np.array([[sample_t(i), *expected_values(name, i, nvals)] for i in range(n)])
        np.testing.assert_array_equal(arr.data, expected)
        assert np.all(np.diff(arr.receive_ns) >= 0)
        stamps.append(arr.receive_ns)
    all_ns = np.concatenate(stamps)
    assert meta["starting_time"]["nanoseconds_since_epoch"] == all_ns.min()
    assert meta["duration"]["nanoseconds"] == all_ns.max() - all_ns.min()
    # received after sent (same machine, same wall clock), span ~ the 2 s sent
    assert all_ns.min() >= info["first_wall_ns"]
    assert info["last_wall_ns"] - 50_000_000 <= all_ns.max() <= info["last_wall_ns"] + 2e9
    span = (stamps[0][-1] - stamps[0][0]) * 1e-9
    assert abs(span - 1.999) < 0.3, span

    # second reader: mcap + mcap_ros2
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(bag / "bag.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary_rec = reader.get_summary()
        assert summary_rec is not None and summary_rec.statistics.message_count == 2 * n
        counts: dict[str, int] = {}
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert schema.name == FLOAT64_MULTI_ARRAY and channel.message_encoding == "cdr"
            i = counts.get(channel.topic, 0)
            nvals = 3 if channel.topic == "/state" else 1
            assert list(decoded.data) == [sample_t(i), *expected_values(channel.topic, i, nvals)]
            counts[channel.topic] = i + 1
        assert counts == {"/state": n, "/control": n}
        for channel in summary_rec.channels.values():
            profiles = YAML(typ="safe").load(channel.metadata["offered_qos_profiles"])
            assert profiles == topics[channel.topic]["topic_metadata"]["offered_qos_profiles"]
        f.seek(0)
        records = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    # the copy inside the mcap file: as metadata.yaml but for ros_distro (bag_writer's docstring)
    embedded = YAML(typ="safe").load(records["rosbag2"]["serialized_metadata"])
    assert embedded == {**meta, "ros_distro": "rosbags"}


def test_record_sqlite3_with_namespace_param_override_and_duration(
    procs: Procs, tmp_path: Path
) -> None:
    bag = tmp_path / "bag_db"
    n = 500
    rec = procs.module(
        "pt_bag.record_node", "--out", bag, "--topics", "state", "control",
        "--duration", "6",
        "--ros-args", "-r", "__ns:=/sim", "-p", "storage:=sqlite3",
    )
    pub = procs.start(PUBLISHER, "--topic", "/sim/state:3", "--topic", "/sim/control:1",
                      "--count", str(n))
    rc, out, err = procs.finish(pub, timeout=30)
    assert rc == 0, err
    info = last_json(out)
    rc, out, err = procs.finish(rec, timeout=20)  # --duration ends it
    assert rc == 0, err
    assert "/sim/state=500" in out and "/sim/control=500" in out, out

    meta = read_metadata(bag)
    assert meta["storage_identifier"] == "sqlite3" and meta["ros_distro"] == "jazzy"
    assert meta["relative_file_paths"] == ["bag_db.db3"]
    for entry in meta["topics_with_message_count"]:
        assert entry["message_count"] == n
        assert entry["topic_metadata"]["type_description_hash"] == \
            info["type_hash"][entry["topic_metadata"]["name"]]
    arr = read_array(bag, "/sim/state")
    assert len(arr) == n and arr.data[-1, 1] == 10.0 * (n - 1) + 1
    with sqlite3.connect(bag / "bag_db.db3") as db:
        assert db.execute("SELECT ros_distro FROM schema").fetchone()[0] == "jazzy"
        qos_text = db.execute("SELECT offered_qos_profiles FROM topics").fetchone()[0]
    assert set(YAML(typ="safe").load(qos_text)[0]) == QOS_KEYS


def test_record_refuses_a_bad_parameter_with_its_rule(procs: Procs, tmp_path: Path) -> None:
    """``pt-record`` with a value that breaks its rule: exit 1, the rule on stderr, no bag."""
    bag = tmp_path / "bag"
    rc, out, err = procs.finish(procs.module("pt_bag.record_node", "--out", bag,
                                             "--ros-args", "-p", "duration:=-1.0"))
    assert rc == 1, (out, err)
    assert "pt-record: error: record_node: invalid parameter(s): record_node.duration: " \
        "must lie in [0, 1e+09], got -1.0" in err, err
    assert not bag.exists()


def test_export_csv(procs: Procs, tmp_path: Path) -> None:
    bag = tmp_path / "syn"
    write_synthetic_bag(bag, n=200, extras=True)
    out_dir = tmp_path / "csv"
    rc, out, err = procs.finish(procs.module("pt_bag.export_bag", bag, "--csv", out_dir))
    assert rc == 0, err
    files = sorted(p.name for p in out_dir.iterdir())
    assert files == ["clock.csv", "control.csv", "controller__status.csv", "diagnostics.csv",
                     "state.csv", "state_estimate.csv"]
    with open(out_dir / "state.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["receive_time_ns", "t", "x1", "x2", "x3"]
    assert len(rows) == 201
    assert int(rows[6][0]) == 1_005_000_000
    assert [float(v) for v in rows[6][1:]] == [0.005, 51.0, 52.0, 53.0]
    with open(out_dir / "controller__status.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["receive_time_ns", "t", "phase", "tp", "T"] and len(rows) == 3
    with open(out_dir / "diagnostics.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[1] == ["1500000000", "1000000005", "plant", "1", "late", "sim", "rate", "1000"]
    with open(out_dir / "clock.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["receive_time_ns", "clock_ns", "clock_s"] and rows[3][1] == "2000000"


def test_plot_png(procs: Procs, tmp_path: Path) -> None:
    from pt_bag.plot_bag import find_marks

    bag = tmp_path / "syn"
    write_synthetic_bag(bag, n=1000, extras=True)
    assert find_marks(bag) == {"tp": 0.6, "T": 0.8}
    out_dir = tmp_path / "png"
    rc, out, err = procs.finish(procs.module("pt_bag.plot_bag", bag, "--out", out_dir,
                                             "--tp", "0.5", "--dpi", "100"))
    assert rc == 0, err
    names = {"states.png", "control.png", "norm.png", "estimation_error.png"}
    assert {p.name for p in out_dir.iterdir()} == names
    for name in names:
        data = (out_dir / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


def test_plot_a_setpoint_run_with_its_parameter_file(procs: Procs, tmp_path: Path) -> None:
    """``--params-file``: the marks are the file's reach times (start + tp), the figures the
    error's; a file that is not a valid parameter file is an error, not a silent plot.
    """
    bag = tmp_path / "syn"
    write_synthetic_bag(bag, n=300)
    params = SRC / "pt_bringup" / "config" / "example4_setpoints.yaml"
    out_dir = tmp_path / "png"
    rc, out, err = procs.finish(procs.module("pt_bag.plot_bag", bag, "--out", out_dir,
                                             "--params-file", params, "--dpi", "80"),
                                timeout=120)   # matplotlib's import: 25 s at load 8
    assert rc == 0, err
    assert {p.name for p in out_dir.iterdir()} == {"states.png", "control.png", "norm.png"}
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    order: 0\n")
    rc, out, err = procs.finish(procs.module("pt_bag.plot_bag", bag, "--out", tmp_path / "x",
                                             "--params-file", bad), timeout=120)
    assert rc == 1 and "pt-plot: error:" in err and "order" in err, err


def test_replay_timed_with_remap_and_rate(procs: Procs, tmp_path: Path) -> None:
    # 200 Hz, not 1 kHz: at --rate 2 the Python test subscriber then gets 800 messages/s,
    # which it keeps up with on a loaded machine, so its receive times show the replay's
    # timing (at 4000 messages/s it fell behind steadily and the span measured the
    # subscriber: 1.1-1.4 s instead of 0.5 s).
    bag = tmp_path / "syn"
    n, rate = 200, 200.0  # 0.995 s of bag
    write_synthetic_bag(bag, n=n, rate=rate)
    sub = procs.start(SUBSCRIBER, "--topic", "state", "--topic", "ctl",
                      "--expect", str(2 * n), "--timeout", "20")
    rep = procs.module("pt_bag.replay", bag, "--rate", "2.0", "--remap", "control:=ctl",
                       "--wait-subscribers", "1")
    rc, out, err = procs.finish(rep, timeout=25)
    assert rc == 0, err
    assert f"/control->/ctl={n}" in out and f"/state={n}" in out, out
    assert 0.45 < play_seconds(out) < 0.6, out  # 0.995 s of bag at rate 2
    rc, out, err = procs.finish(sub)
    got = last_json(out)
    assert got["counts"] == {"state": n, "ctl": n}
    assert got["labels"] == {"state": "t,x1,x2,x3", "ctl": "t,u"}
    for i in (0, 1, n // 2, n - 1):
        assert got["data"]["state"][i] == [sample_t(i, rate), *expected_values("state", i, 3)]
        assert got["data"]["ctl"][i] == [sample_t(i, rate), *expected_values("control", i, 1)]
    recv = np.array(got["recv"]["state"])
    span = recv[-1] - recv[0]
    assert 0.35 < span < 0.8, span  # 0.995 s of bag at rate 2


def test_replay_topic_filter_as_fast_as_possible(procs: Procs, tmp_path: Path) -> None:
    bag = tmp_path / "syn"
    write_synthetic_bag(bag, n=1000)
    sub = procs.start(SUBSCRIBER, "--topic", "state", "--topic", "control",
                      "--expect", "1000", "--timeout", "20")
    rep = procs.module("pt_bag.replay", bag, "--rate", "0", "--topics", "state",
                       "--wait-subscribers", "1")
    rc, rep_out, err = procs.finish(rep, timeout=25)
    assert rc == 0, err
    rc, out, err = procs.finish(sub)
    got = last_json(out)
    assert got["counts"] == {"state": 1000}  # and nothing on control
    assert [d[0] for d in got["data"]["state"]] == [sample_t(i) for i in range(1000)]
    # published much faster than the recorded 1 s (delivery of a flood may need
    # a DDS repair, so the subscriber's receive span is not checked)
    assert "published /state=1000" in rep_out
    assert play_seconds(rep_out) < 0.5, rep_out


def test_replay_lockstep(procs: Procs, tmp_path: Path) -> None:
    bag = tmp_path / "syn"
    n = 500
    write_synthetic_bag(bag, n=n)
    echo = procs.start(SUBSCRIBER, "--topic", "state", "--echo-to", "control",
                       "--expect", str(n), "--timeout", "25")
    rep = procs.module("pt_bag.replay", bag, "--lockstep-with", "control",
                       "--lockstep-timeout", "3")
    rc, out, err = procs.finish(rep, timeout=25)
    assert rc == 0, err
    assert f"/state={n} in {n} steps, {n} answers on /control" in out, out
    assert "not replaying /control" in err
    rc, out, err = procs.finish(echo)
    got = last_json(out)
    assert got["counts"] == {"state": n} and got["echoed"] == n
    assert [d[0] for d in got["data"]["state"]] == [sample_t(i) for i in range(n)]


def test_replay_lockstep_timeout_is_an_error(procs: Procs, tmp_path: Path) -> None:
    bag = tmp_path / "syn"
    write_synthetic_bag(bag, n=100)
    echo = procs.start(SUBSCRIBER, "--topic", "state", "--echo-to", "control",
                       "--answers", "5", "--timeout", "25")
    rep = procs.module("pt_bag.replay", bag, "--topics", "state",
                       "--lockstep-with", "control", "--lockstep-timeout", "1")
    rc, out, err = procs.finish(rep, timeout=25)
    assert rc == 3, (out, err)
    assert "no message on /control within 1.0 s after step 6" in err, err
    assert "t=0.005" in err
    procs.stop(echo)


def test_replay_without_answer_publisher_fails_clearly(procs: Procs, tmp_path: Path) -> None:
    bag = tmp_path / "syn"
    write_synthetic_bag(bag, n=10)
    rep = procs.module("pt_bag.replay", bag, "--lockstep-with", "answer",
                       "--wait-timeout", "1")
    rc, out, err = procs.finish(rep, timeout=20)
    assert rc == 1 and "no publisher on /answer" in err, err


# ---------------------------------------------------------------- unit tests


def test_qos_conversion_and_helpers() -> None:
    from rclpy.duration import Duration
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                           ReliabilityPolicy)
    from rosbags.interfaces import (QosDurability, QosHistory, QosLiveliness, QosReliability,
                                    QosTime)

    from pt_bag.record_node import split_ros_args
    from pt_bag.replay import parse_remaps

    inf = Duration(nanoseconds=2**63 - 1)
    offered = QoSProfile(  # what rclpy reports for a Fast DDS publisher
        history=HistoryPolicy.UNKNOWN, depth=0, reliability=ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL, liveliness=LivelinessPolicy.AUTOMATIC,
        deadline=inf, lifespan=inf, liveliness_lease_duration=inf)
    qos = bag_writer.qos_from_rclpy(offered)
    assert qos.history == QosHistory.UNKNOWN and qos.depth == 0
    assert qos.reliability == QosReliability.BEST_EFFORT
    assert qos.durability == QosDurability.TRANSIENT_LOCAL
    assert qos.liveliness == QosLiveliness.AUTOMATIC
    assert qos.deadline == qos.lifespan == qos.liveliness_lease_duration == QosTime(
        9223372036, 854775807)
    assert qos == make_qos("best_effort", "transient_local")
    assert split_ros_args(["--out", "b", "--ros-args", "-r", "a:=b", "--", "x:=y"]) == (
        ["--out", "b", "x:=y"], ["--ros-args", "-r", "a:=b", "--"])
    assert parse_remaps(["control:=ctl", "/a/b:=/c"]) == {"/control": "ctl", "/a/b": "/c"}
    with pytest.raises(ValueError):
        parse_remaps(["nope"])
    names = ["/sim/state", "/control", "/plant/status"]
    assert bag_io.resolve_topic(names, "control") == "/control"
    assert bag_io.resolve_topic(names, "state") == "/sim/state"
    assert bag_io.resolve_topic(names, "output") is None


def test_writer_refuses_existing_dir_and_bad_storage(tmp_path: Path) -> None:
    from rosbags.rosbag2 import WriterError

    (tmp_path / "exists").mkdir()
    with pytest.raises(WriterError):
        BagWriter(tmp_path / "exists")
    with pytest.raises(ValueError, match="storage"):
        BagWriter(tmp_path / "x", storage="bag")
    write_synthetic_bag(tmp_path / "db", n=20, storage="sqlite3")
    assert len(read_array(tmp_path / "db", "state")) == 20
    assert read_metadata(tmp_path / "db")["ros_distro"] == "jazzy"

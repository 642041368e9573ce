"""What ``bag_writer.BagWriter`` writes, pinned key by key (no ROS processes).

``metadata.yaml`` is what Jazzy's ``ros2 bag info`` / ``play`` read for a bag directory, so
every key and value of it is pinned here for both storages, parsed with PyYAML (not the
ruamel.yaml that wrote it). The storage files are checked too: the SQLite3 tables Jazzy
reads, and for MCAP what the module docstring of ``bag_writer`` lists as left as rosbags wrote
it (the embedded copy of the metadata says ``ros_distro: rosbags``, channels carry no
``topic_type_hash``), so that the docstring cannot drift from the files.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np
import pytest
import yaml

from pt_bag.bag_io import CLOCK, FLOAT64_MULTI_ARRAY, jazzy_typestore, read_array
from pt_bag.bag_writer import BagWriter, make_qos

#: The type hashes of the live Jazzy topics (``get_publishers_info_by_topic`` of an rclpy
#: 7.1.6 publisher of each type); the recorder test compares against the live hash too.
RIHS01 = {
    FLOAT64_MULTI_ARRAY: "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f",
    CLOCK: "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
}
INF = {"sec": 9223372036, "nsec": 854775807}  # RMW_DURATION_INFINITE as Jazzy writes it


def qos(reliability: str, durability: str = "volatile", history: str = "unknown",
        depth: int = 0) -> dict:
    """One offered QoS profile in Jazzy's version-9 ``metadata.yaml`` spelling."""
    return {"history": history, "depth": depth, "reliability": reliability,
            "durability": durability, "deadline": INF, "lifespan": INF,
            "liveliness": "automatic", "liveliness_lease_duration": INF,
            "avoid_ros_namespace_conventions": False}


STATE_QOS = [qos("reliable")]
CLOCK_QOS = [qos("best_effort"), qos("reliable", "transient_local", "keep_last", 1)]
CUSTOM = {"recorder": "pt_bag.test", "note": "two words: and a colon"}


def write_bag(path: Path, storage: str) -> None:
    """Two ``/state`` messages and one ``/clock`` between them."""
    store = jazzy_typestore()
    T = store.types
    arr = T[FLOAT64_MULTI_ARRAY](layout=T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0),
                                 data=np.array([0.0, 1.5]))
    clock = T[CLOCK](clock=T["builtin_interfaces/msg/Time"](sec=0, nanosec=1000))
    with BagWriter(path, storage=storage, custom_data=CUSTOM) as bag:
        bag.add_topic("/state", FLOAT64_MULTI_ARRAY, [make_qos()])
        bag.add_topic("/clock", CLOCK, [make_qos("best_effort"),
                                        make_qos("reliable", "transient_local", "keep_last", 1)])
        bag.write_message("/state", 1_000_000_000, arr)
        bag.write_message("/clock", 1_000_200_000, clock)
        bag.write_message("/state", 1_000_500_000, arr)


def expected_info(storage: str, file: str) -> dict:
    span = {"duration": {"nanoseconds": 500_000},
            "starting_time": {"nanoseconds_since_epoch": 1_000_000_000}}
    return {
        "version": 9,
        "storage_identifier": storage,
        "relative_file_paths": [file],
        **span,
        "message_count": 3,
        "topics_with_message_count": [
            {"message_count": 2, "topic_metadata": {
                "name": "/state", "type": FLOAT64_MULTI_ARRAY, "serialization_format": "cdr",
                "offered_qos_profiles": STATE_QOS,
                "type_description_hash": RIHS01[FLOAT64_MULTI_ARRAY]}},
            {"message_count": 1, "topic_metadata": {
                "name": "/clock", "type": CLOCK, "serialization_format": "cdr",
                "offered_qos_profiles": CLOCK_QOS, "type_description_hash": RIHS01[CLOCK]}},
        ],
        "compression_format": "",
        "compression_mode": "",
        "files": [{"path": file, **span, "message_count": 3}],
        "custom_data": CUSTOM,
        "ros_distro": "jazzy",
    }


@pytest.mark.parametrize("storage, suffix", [("mcap", "mcap"), ("sqlite3", "db3")])
def test_metadata_yaml_is_pinned(tmp_path: Path, storage: str, suffix: str) -> None:
    bag = tmp_path / f"bag_{storage}"
    write_bag(bag, storage)
    assert sorted(p.name for p in bag.iterdir()) == sorted(["metadata.yaml",
                                                            f"bag_{storage}.{suffix}"])
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    assert meta == {"rosbag2_bagfile_information":
                    expected_info(storage, f"bag_{storage}.{suffix}")}
    assert read_array(bag, "state").data.tolist() == [[0.0, 1.5], [0.0, 1.5]]


def test_sqlite3_tables_say_jazzy(tmp_path: Path) -> None:
    bag = tmp_path / "db"
    write_bag(bag, "sqlite3")
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    with sqlite3.connect(bag / "db.db3") as db:
        assert db.execute("SELECT schema_version, ros_distro FROM schema").fetchall() == [
            (4, "jazzy")]
        rows = db.execute("SELECT metadata_version, metadata FROM metadata").fetchall()
        topics = db.execute("SELECT name, type, serialization_format, offered_qos_profiles, "
                            "type_description_hash FROM topics ORDER BY id").fetchall()
        defs = db.execute("SELECT topic_type, encoding, type_description_hash "
                          "FROM message_definitions ORDER BY id").fetchall()
    assert len(rows) == 1 and rows[0][0] == 9
    assert yaml.safe_load(rows[0][1]) == info          # the copy Jazzy's sqlite3 plugin reads
    assert [(n, t, f, yaml.safe_load(q), h) for n, t, f, q, h in topics] == [
        ("/state", FLOAT64_MULTI_ARRAY, "cdr", STATE_QOS, RIHS01[FLOAT64_MULTI_ARRAY]),
        ("/clock", CLOCK, "cdr", CLOCK_QOS, RIHS01[CLOCK])]
    assert defs == [(FLOAT64_MULTI_ARRAY, "ros2msg", RIHS01[FLOAT64_MULTI_ARRAY]),
                    (CLOCK, "ros2msg", RIHS01[CLOCK])]


def test_mcap_file_is_what_the_docstring_says(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    bag = tmp_path / "m"
    write_bag(bag, "mcap")
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    with open(bag / "m.mcap", "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == 3
        schemas = {s.id: (s.name, s.encoding) for s in summary.schemas.values()}
        channels = {c.topic: (schemas[c.schema_id], c.message_encoding, dict(c.metadata))
                    for c in summary.channels.values()}
        f.seek(0)
        records = [(m.name, m.metadata) for m in make_reader(f).iter_metadata()]
    for topic, msgtype, offered in (("/state", FLOAT64_MULTI_ARRAY, STATE_QOS),
                                    ("/clock", CLOCK, CLOCK_QOS)):
        (name, encoding), message_encoding, metadata = channels[topic]
        assert (name, encoding, message_encoding) == (msgtype, "ros2msg", "cdr")
        assert list(metadata) == ["offered_qos_profiles"]   # Jazzy adds topic_type_hash
        assert yaml.safe_load(metadata["offered_qos_profiles"]) == offered
    assert [name for name, _ in records] == ["rosbag2"]
    embedded = yaml.safe_load(records[0][1]["serialized_metadata"])
    assert embedded == {**info, "ros_distro": "rosbags"}    # Jazzy: its own distro


def test_an_error_inside_the_writer_leaves_no_metadata(tmp_path: Path) -> None:
    bag = tmp_path / "broken"
    with pytest.raises(RuntimeError, match="stop"):
        with BagWriter(bag) as writer:
            writer.add_topic("/state", FLOAT64_MULTI_ARRAY, [make_qos()])
            raise RuntimeError("stop")
    assert bag.is_dir() and not (bag / "metadata.yaml").exists()

"""Read rosbag2 bags with :mod:`rosbags`; the names the bag tools share.

Nothing here imports rclpy, so the readers work on any machine with
``rosbags`` and ``numpy``. Bags are written by :mod:`pt_bag.bag_writer`.

:func:`iter_messages` yields ``(topic, receive_timestamp_ns, message)`` with
messages deserialised by rosbags (for types the bag embeds but the Jazzy
type store lacks, the embedded definitions are used), :func:`iter_raw` the
CDR bytes instead, and :func:`read_array` collects one
``std_msgs/msg/Float64MultiArray`` topic of the pt_control wire convention
(``data[0]`` = sample time, layout label = field names) into a numpy array.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator, cast

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection, Qos
from rosbags.typesys import Stores, get_typestore
from ruamel.yaml import YAML

__all__ = [
    "FLOAT64_MULTI_ARRAY",
    "CLOCK",
    "DIAGNOSTIC_ARRAY",
    "ArrayTopic",
    "jazzy_typestore",
    "metadata_yaml",
    "bag_topics",
    "bag_connections",
    "resolve_topic",
    "iter_raw",
    "iter_messages",
    "read_array",
    "read_metadata",
    "read_trajectory",
]

FLOAT64_MULTI_ARRAY = "std_msgs/msg/Float64MultiArray"
CLOCK = "rosgraph_msgs/msg/Clock"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"


@functools.lru_cache(maxsize=1)
def jazzy_typestore() -> Any:
    """Return the (cached) rosbags type store of ROS 2 Jazzy's message types."""
    return get_typestore(Stores.ROS2_JAZZY)


def metadata_yaml() -> YAML:
    """The YAML (de)serialiser of ``metadata.yaml``: safe, block style, no line folding."""
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    yaml.width = 4096  # keep long scalars (type hashes) on one line
    return yaml



def read_metadata(path: Path | str) -> dict[str, Any]:
    """Return ``rosbag2_bagfile_information`` of a bag's ``metadata.yaml``."""
    data = metadata_yaml().load((Path(path) / "metadata.yaml").read_text("utf8"))
    return cast(dict, data["rosbag2_bagfile_information"])


def _reader(path: Path | str) -> AnyReader:
    return AnyReader([Path(path)], default_typestore=jazzy_typestore())


def bag_topics(path: Path | str) -> dict[str, tuple[str, int]]:
    """Return ``{topic: (msgtype, message_count)}`` of a bag."""
    with _reader(path) as reader:
        return {
            name: (info.msgtype or "", info.msgcount) for name, info in reader.topics.items()
        }


def bag_connections(path: Path | str) -> dict[str, tuple[str, list[Qos]]]:
    """Return ``{topic: (msgtype, offered_qos_profiles)}`` of a bag.

    The QoS list joins the profiles of all connections of a topic (empty
    when the recorder stored none).
    """
    out: dict[str, tuple[str, list[Qos]]] = {}
    with _reader(path) as reader:
        for conn in reader.connections:
            offered = list(getattr(conn.ext, "offered_qos_profiles", []) or [])
            if conn.topic in out:
                out[conn.topic][1].extend(offered)
            else:
                out[conn.topic] = (conn.msgtype, offered)
    return out


def resolve_topic(available: Iterable[str], name: str) -> str | None:
    """Find ``name`` among bag topic names.

    Matching order: exact; with a leading ``/``; any topic ending in
    ``/name`` (the first, in sorted order). Returns ``None`` if none match.
    """
    names = sorted(available)
    if name in names:
        return name
    absolute = "/" + name.lstrip("/")
    if absolute in names:
        return absolute
    suffix = "/" + name.strip("/")
    for candidate in names:
        if candidate.endswith(suffix):
            return candidate
    return None


def _select(reader: AnyReader, topics: Iterable[str] | None) -> list[Connection]:
    if topics is None:
        return list(reader.connections)
    names = list(reader.topics)
    wanted = {resolve_topic(names, t) for t in topics} - {None}
    return [c for c in reader.connections if c.topic in wanted]


def iter_raw(
    path: Path | str, topics: Iterable[str] | None = None
) -> Iterator[tuple[Connection, int, bytes]]:
    """Yield ``(connection, receive_timestamp_ns, cdr_bytes)`` in time order."""
    with _reader(path) as reader:
        conns = _select(reader, topics)
        if not conns:
            return
        yield from reader.messages(connections=conns)


def iter_messages(
    path: Path | str, topics: Iterable[str] | None = None
) -> Iterator[tuple[str, int, Any]]:
    """Yield ``(topic, receive_timestamp_ns, message)`` in time order.

    Parameters
    ----------
    path
        Bag directory.
    topics
        Topic names to read (matched by :func:`resolve_topic`); ``None`` = all.

    Notes
    -----
    Messages that fail to deserialise are skipped.
    """
    with _reader(path) as reader:
        conns = _select(reader, topics)
        if not conns:
            return
        for conn, ts, raw in reader.messages(connections=conns):
            try:
                msg = reader.deserialize(raw, conn.msgtype)
            except Exception:  # noqa: BLE001 - a bad record must not stop a read
                continue
            yield conn.topic, ts, msg


@dataclass
class ArrayTopic:
    """One Float64MultiArray topic of a bag, in the pt_control wire convention.

    Attributes
    ----------
    topic
        Topic name as stored in the bag.
    labels
        Field names from the first message's layout label (``["t", "x1", ...]``);
        generic ``c<i>`` names pad it when a message is longer.
    receive_ns
        Receive timestamps (int64 ns), shape ``(N,)``.
    data
        Message data, shape ``(N, M)``; shorter messages are padded with NaN.
    """

    topic: str
    labels: list[str]
    receive_ns: np.ndarray
    data: np.ndarray

    @property
    def t(self) -> np.ndarray:
        """Sample times ``data[:, 0]``."""
        return self.data[:, 0] if self.data.size else np.zeros(0)

    def column(self, label: str) -> np.ndarray:
        """Return the column called ``label``."""
        return self.data[:, self.labels.index(label)]

    def unique(self, strict: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """``(t, values)``: one row per sample time, in time order, the first copy of each
        (:func:`pt_core.simulate.unique_samples`, ``strict`` refuses a time repeated with
        other values); ``values`` are the columns after ``t``.
        """
        from pt_core.simulate import unique_samples
        return unique_samples(self.t, self.data[:, 1:], strict)

    def __len__(self) -> int:
        return int(self.receive_ns.shape[0])


def _labels_of(msg: Any) -> list[str]:
    dims = getattr(getattr(msg, "layout", None), "dim", None) or []
    if not dims:
        return []
    label = str(dims[0].label)
    return [s.strip() for s in label.split(",")] if label else []


def read_array(path: Path | str, topic: str) -> ArrayTopic:
    """Read a Float64MultiArray topic into an :class:`ArrayTopic`.

    Raises
    ------
    KeyError
        The bag has no such topic.
    TypeError
        The topic is not a Float64MultiArray.
    """
    topics = bag_topics(path)
    name = resolve_topic(topics, topic)
    if name is None:
        raise KeyError(f"topic {topic!r} not in bag {path} (has {sorted(topics)})")
    if topics[name][0] != FLOAT64_MULTI_ARRAY:
        raise TypeError(f"{name} is {topics[name][0]}, not {FLOAT64_MULTI_ARRAY}")
    labels: list[str] = []
    stamps: list[int] = []
    rows: list[np.ndarray] = []
    for _, ts, msg in iter_messages(path, [name]):
        if not labels:
            labels = _labels_of(msg)
        stamps.append(ts)
        rows.append(np.asarray(msg.data, dtype=float))
    width = max([len(labels)] + [r.shape[0] for r in rows]) if (rows or labels) else 0
    labels = labels + [f"c{i}" for i in range(len(labels), width)]
    data = np.full((len(rows), width), math.nan)
    for i, r in enumerate(rows):
        data[i, : r.shape[0]] = r
    return ArrayTopic(name, labels, np.asarray(stamps, dtype=np.int64), data)


def read_trajectory(path: Path | str, controller: Any = None, state_topic: str = "state",
                    control_topic: str = "control", estimate_topic: str | None = None) -> Any:
    """A recorded closed-loop run as a :class:`pt_core.simulate.Trajectory`.

    The samples that have a state and a control of their own (and an estimate, with
    ``estimate_topic``), each time once, in time order.  With ``controller`` (the
    controller's resolved parameters, e.g. ``ClosedLoopConfig.controller``) the run carries
    that file's reference (:func:`pt_core.reference.reference_along`): a setpoint or
    trajectory changed at run time is not in it.
    """
    from pt_core.reference import reference_along
    from pt_core.simulate import Trajectory

    t, x = read_array(path, state_topic).unique()
    tu, u = read_array(path, control_topic).unique()
    common = np.intersect1d(t, tu)
    xhat = None
    if estimate_topic is not None:
        te, xe = read_array(path, estimate_topic).unique()
        common = np.intersect1d(common, te)
        xhat = xe[np.searchsorted(te, common)]
    xs = x[np.searchsorted(t, common)]
    us = u[np.searchsorted(tu, common), 0]
    ref = seg_start = None
    if controller is not None:
        ref, seg_start = reference_along(controller, common)
    return Trajectory(common, xs, us, xs[:, 0], xhat, ref=ref, segment_start=seg_start)

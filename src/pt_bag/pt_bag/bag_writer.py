"""Write rosbag2 bags (format version 9, ``ros_distro: jazzy``) with :mod:`rosbags`.

:class:`BagWriter` writes a rosbag2 bag of format version 9 (what Jazzy's
``ros2 bag record`` writes), MCAP storage by default, SQLite3 on request,
through rosbags' public API only: ``rosbags.rosbag2.Writer(path, version=9,
storage_plugin=...)``, ``set_custom_data``, ``add_connection(...,
offered_qos_profiles=...)``, ``write``, ``close``. That API already writes what
Jazzy's readers use: in ``metadata.yaml`` version 9, ``storage_identifier``,
the storage file, start, duration and message counts (per topic and per file),
each topic's ``type``, ``serialization_format: cdr``, its
``offered_qos_profiles`` in the version-9 spelling (a list of dicts,
``history: unknown``, ``reliability: reliable``, infinite durations as
``sec: 9223372036, nsec: 854775807``), ``type_description_hash`` (the RIHS01
hash) and ``custom_data``; the same QoS and hash in the storage file (MCAP
channel metadata; SQLite3 ``topics`` and ``message_definitions`` tables).

The one thing it cannot say is the distribution: rosbags writes
``ros_distro: rosbags``. :func:`_say_jazzy` rewrites it to ``jazzy`` after
rosbags closed the bag, in ``metadata.yaml`` and, for SQLite3, in the
database's ``schema`` table and its copy of the metadata (``metadata``
table). ``test/test_bag_metadata.py`` pins the resulting ``metadata.yaml``
of both storages.

What still differs from a bag of Jazzy's ``ros2 bag record`` (rosbag2 0.26.x):

* MCAP, inside the ``.mcap`` file: the ``rosbag2`` metadata record (rosbags'
  copy of ``metadata.yaml``) says ``ros_distro: rosbags``, and the channels
  carry ``offered_qos_profiles`` but no ``topic_type_hash``. Rewriting either
  means rewriting the whole file, so they stay. rosbag2 reads them only for a
  bag without ``metadata.yaml`` (``ros2 bag info`` / ``play`` given the
  ``.mcap`` file itself, ``ros2 bag reindex``) and then reports ``ros_distro:
  rosbags`` and an empty ``type_description_hash``; a bag directory is read
  from its ``metadata.yaml``. The MCAP header names the library
  ``rosbags-<version>``.
* The storage file is ``<bag>.mcap`` / ``<bag>.db3``; Jazzy names its first
  file ``<bag>_0.mcap``. Readers follow ``relative_file_paths``.
* MCAP messages have publish time = log (receive) time; Jazzy's recorder puts
  the DDS source timestamp in the publish time.
* ``metadata.yaml`` lists its keys alphabetically (yaml-cpp writes them in
  declaration order).

Nothing here imports rclpy: :func:`qos_from_rclpy` converts an rclpy QoS
profile by its attributes.
"""

from __future__ import annotations

import sqlite3
from contextlib import closing
from dataclasses import dataclass, field
from io import StringIO
from pathlib import Path
from typing import Any, Sequence

from rosbags.interfaces import (
    Connection,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer

from pt_bag.bag_io import jazzy_typestore, metadata_yaml

__all__ = [
    "ROS_DISTRO",
    "INFINITE_NS",
    "STORAGE_PLUGINS",
    "BagWriter",
    "make_qos",
    "qos_from_rclpy",
    "ns_to_qos_time",
]

ROS_DISTRO = "jazzy"

#: ``RMW_DURATION_INFINITE`` in nanoseconds (``rclpy`` reports it this way).
INFINITE_NS = 2**63 - 1

#: Storage names accepted by :class:`BagWriter` (the ``--storage`` values).
STORAGE_PLUGINS: dict[str, StoragePlugin] = {
    "mcap": StoragePlugin.MCAP,
    "sqlite3": StoragePlugin.SQLITE3,
}


# --------------------------------------------------------------------------- QoS


def ns_to_qos_time(ns: int) -> QosTime:
    """Convert a duration in ns to rosbag2's ``{sec, nsec}`` (infinite stays infinite).

    ``2**63 - 1`` ns gives ``sec = 9223372036, nsec = 854775807``, which is
    exactly ``RMW_DURATION_INFINITE`` as Jazzy's recorder writes it.
    """
    ns = max(0, int(ns))
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def make_qos(
    reliability: str = "reliable",
    durability: str = "volatile",
    history: str = "unknown",
    depth: int = 0,
) -> Qos:
    """Build a rosbags :class:`~rosbags.interfaces.Qos` with infinite durations.

    The defaults reproduce what Fast DDS reports for a default rclpy publisher
    (history is not part of the discovery data, hence ``unknown`` / depth 0).

    Parameters
    ----------
    reliability, durability, history
        Lower-case rmw names (``"reliable"``, ``"best_effort"``,
        ``"transient_local"``, ``"keep_last"`` ...).
    depth
        History depth.
    """
    inf = ns_to_qos_time(INFINITE_NS)
    return Qos(
        QosHistory[history.upper()],
        int(depth),
        QosReliability[reliability.upper()],
        QosDurability[durability.upper()],
        inf,
        inf,
        QosLiveliness.AUTOMATIC,
        inf,
        False,
    )


def _duration_ns(value: Any) -> int:
    """Return the ns of an ``rclpy.duration.Duration``-like value (or of an int)."""
    ns = getattr(value, "nanoseconds", value)
    return int(ns)


def qos_from_rclpy(profile: Any) -> Qos:
    """Convert an ``rclpy.qos.QoSProfile`` (duck-typed) to a rosbags ``Qos``.

    rclpy's policy enums carry the rmw integer values, which rosbags' enums
    share, so the conversion is value by value.
    """

    def enum(cls: type, value: Any) -> Any:
        try:
            return cls(int(value))
        except (TypeError, ValueError):
            return cls.UNKNOWN

    return Qos(
        enum(QosHistory, profile.history),
        int(profile.depth),
        enum(QosReliability, profile.reliability),
        enum(QosDurability, profile.durability),
        ns_to_qos_time(_duration_ns(profile.deadline)),
        ns_to_qos_time(_duration_ns(profile.lifespan)),
        enum(QosLiveliness, profile.liveliness),
        ns_to_qos_time(_duration_ns(profile.liveliness_lease_duration)),
        bool(profile.avoid_ros_namespace_conventions),
    )


# ------------------------------------------------------------------------ writer


def _dump(data: Any) -> str:
    out = StringIO()
    metadata_yaml().dump(data, out)
    return out.getvalue()


def _say_jazzy(bag: Path) -> None:
    """Replace the ``ros_distro: rosbags`` that rosbags writes by ``jazzy``.

    Called once rosbags' ``Writer.close`` has finished the bag: rewrites
    ``metadata.yaml`` (atomically) and, for SQLite3 storage, the ``schema``
    table's ``ros_distro`` and the ``metadata`` table's copy of the metadata,
    which is what Jazzy's recorder writes there. This is the only place that
    edits what rosbags wrote; see the module docstring for what is left as
    rosbags wrote it.

    Parameters
    ----------
    bag
        The bag directory, closed by rosbags.
    """
    path = bag / "metadata.yaml"
    data = metadata_yaml().load(path.read_text("utf8"))
    info = data["rosbag2_bagfile_information"]
    info["ros_distro"] = ROS_DISTRO
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(_dump(data), "utf8")
    tmp.replace(path)
    if info["storage_identifier"] != "sqlite3":
        return
    for name in info["relative_file_paths"]:
        with closing(sqlite3.connect(bag / name)) as db, db:
            db.execute("UPDATE schema SET ros_distro = ?", (ROS_DISTRO,))
            for row, text in db.execute("SELECT id, metadata FROM metadata").fetchall():
                copy = metadata_yaml().load(text)
                copy["ros_distro"] = ROS_DISTRO
                db.execute("UPDATE metadata SET metadata = ? WHERE id = ?",
                           (_dump(copy).strip(), row))


@dataclass
class BagWriter:
    """Write a rosbag2 bag (version 9, ``ros_distro: jazzy``); use as a context manager.

    Parameters
    ----------
    path
        Bag directory to create; it must not exist.
    storage
        ``"mcap"`` (default) or ``"sqlite3"``.
    custom_data
        Optional string pairs for ``metadata.yaml``'s ``custom_data``.

    Examples
    --------
    >>> with BagWriter("/tmp/bag") as bag:                    # doctest: +SKIP
    ...     bag.add_topic("/state", FLOAT64_MULTI_ARRAY, [make_qos()])
    ...     bag.write("/state", 1_000, cdr_bytes)
    """

    path: Path | str
    storage: str = "mcap"
    custom_data: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        try:
            plugin = STORAGE_PLUGINS[self.storage.lower()]
        except KeyError:
            raise ValueError(
                f"storage: must be one of {sorted(STORAGE_PLUGINS)}, got {self.storage!r}"
            ) from None
        self._writer = Writer(self.path, version=9, storage_plugin=plugin)
        for key, value in self.custom_data.items():
            self._writer.set_custom_data(key, value)
        self._connections: dict[str, Connection] = {}
        self._counts: dict[str, int] = {}
        self._open = False

    # lifecycle ---------------------------------------------------------------
    def open(self) -> "BagWriter":
        """Create the bag directory and the storage file."""
        self._writer.open()
        self._open = True
        return self

    def close(self) -> None:
        """Finish the storage file and write ``metadata.yaml`` (idempotent)."""
        if self._open:
            self._open = False
            self._writer.close()
            _say_jazzy(self.path)

    def abort(self) -> None:
        """Give up without writing metadata (after an error)."""
        if self._open:
            self._open = False
            self._writer.abort()

    def __enter__(self) -> "BagWriter":
        return self.open()

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None or issubclass(exc_type, (KeyboardInterrupt, SystemExit)):
            self.close()
        else:
            self.abort()

    # topics ------------------------------------------------------------------
    def add_topic(
        self,
        topic: str,
        msgtype: str,
        offered_qos_profiles: Sequence[Qos] = (),
        *,
        msgdef: str | None = None,
        rihs01: str | None = None,
    ) -> Connection:
        """Register a topic (once) and return its connection.

        The message definition and ``RIHS01`` hash come from the Jazzy type
        store unless ``msgdef`` and ``rihs01`` are given.

        Raises
        ------
        ValueError
            The type is unknown to the type store and no definition was given.
        """
        if topic in self._connections:
            return self._connections[topic]
        store = jazzy_typestore()
        if (msgdef is None or rihs01 is None) and msgtype not in store.types:
            raise ValueError(f"{topic}: message type {msgtype!r} unknown to the Jazzy typestore")
        conn = self._writer.add_connection(
            topic,
            msgtype,
            typestore=store,
            msgdef=msgdef,
            rihs01=rihs01,
            offered_qos_profiles=list(offered_qos_profiles),
        )
        self._connections[topic] = conn
        self._counts[topic] = 0
        return conn

    def has_topic(self, topic: str) -> bool:
        """Return whether ``topic`` is registered."""
        return topic in self._connections

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Write one CDR-serialised message of a registered topic."""
        self._writer.write(self._connections[topic], int(timestamp_ns), data)
        self._counts[topic] += 1

    def write_message(self, topic: str, timestamp_ns: int, msg: Any) -> None:
        """Serialise a rosbags message object of a registered topic and write it."""
        conn = self._connections[topic]
        self.write(topic, timestamp_ns, jazzy_typestore().serialize_cdr(msg, conn.msgtype))

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        return dict(self._counts)

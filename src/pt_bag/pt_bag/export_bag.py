"""``pt-export``: write the topics of a bag as CSV files.

Usage::

    pt-export BAG --csv DIR [--topics T [T ...]]

One file per topic, named after the topic (``/state`` -> ``state.csv``,
``/plant/status`` -> ``plant__status.csv``):

* ``std_msgs/msg/Float64MultiArray``: columns ``receive_time_ns`` and then
  the layout labels of the first message (``t,x1,x2,x3``); messages longer
  than the labels get extra columns ``c<i>``, shorter ones empty cells.
  Values are written with full ``repr`` precision (``nan``/``inf`` kept).
* ``rosgraph_msgs/msg/Clock``: ``receive_time_ns,clock_ns,clock_s``.
* ``diagnostic_msgs/msg/DiagnosticArray``: one row per key/value of every
  status (a status without values gives one row with empty key/value):
  ``receive_time_ns,stamp_ns,name,level,message,hardware_id,key,value``.

Other message types are skipped with a note on stderr.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path
from typing import Any, Sequence

from pt_bag.bag_io import (
    CLOCK,
    DIAGNOSTIC_ARRAY,
    FLOAT64_MULTI_ARRAY,
    bag_topics,
    iter_messages,
    resolve_topic,
)

__all__ = ["csv_name", "export_bag", "parse_args", "main"]


def csv_name(topic: str) -> str:
    """Return the CSV file name of a topic (``/plant/status`` -> ``plant__status.csv``)."""
    return topic.strip("/").replace("/", "__") + ".csv"


def _fmt(value: float) -> str:
    return repr(float(value))


def _labels(msg: Any) -> list[str]:
    dims = list(msg.layout.dim)
    if not dims or not dims[0].label:
        return []
    return [s.strip() for s in str(dims[0].label).split(",")]


def _export_array(bag: Path, topic: str, path: Path) -> int:
    rows: list[tuple[int, list[float]]] = []
    labels: list[str] = []
    for _, ts, msg in iter_messages(bag, [topic]):
        got = _labels(msg)
        if not rows:
            labels = got
        elif got != labels:
            print(f"pt-export: note: {topic} changes labels to {got} at {ts} ns",
                  file=sys.stderr)
        rows.append((ts, [float(v) for v in msg.data]))
    width = max([len(labels)] + [len(r) for _, r in rows])
    header = ["receive_time_ns"] + labels + [f"c{i}" for i in range(len(labels), width)]
    with path.open("w", newline="") as f:
        out = csv.writer(f)
        out.writerow(header)
        for ts, values in rows:
            cells = [_fmt(v) for v in values] + [""] * (width - len(values))
            out.writerow([ts, *cells])
    return len(rows)


def _export_clock(bag: Path, topic: str, path: Path) -> int:
    n = 0
    with path.open("w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["receive_time_ns", "clock_ns", "clock_s"])
        for _, ts, msg in iter_messages(bag, [topic]):
            ns = int(msg.clock.sec) * 1_000_000_000 + int(msg.clock.nanosec)
            out.writerow([ts, ns, _fmt(ns * 1e-9)])
            n += 1
    return n


def _export_diagnostics(bag: Path, topic: str, path: Path) -> int:
    n = 0
    with path.open("w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["receive_time_ns", "stamp_ns", "name", "level", "message",
                      "hardware_id", "key", "value"])
        for _, ts, msg in iter_messages(bag, [topic]):
            stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
            for st in msg.status:
                base = [ts, stamp, st.name, int(st.level), st.message, st.hardware_id]
                pairs = [(kv.key, kv.value) for kv in st.values] or [("", "")]
                for key, value in pairs:
                    out.writerow([*base, key, value])
            n += 1
    return n


_EXPORTERS = {
    FLOAT64_MULTI_ARRAY: _export_array,
    CLOCK: _export_clock,
    DIAGNOSTIC_ARRAY: _export_diagnostics,
}


def export_bag(bag: Path | str, out_dir: Path | str,
               topics: Sequence[str] | None = None) -> dict[str, tuple[Path, int]]:
    """Export the topics of ``bag`` into ``out_dir``.

    Returns
    -------
    dict
        ``{topic: (csv_path, messages)}`` of the exported topics.
    """
    bag = Path(bag)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    available = bag_topics(bag)
    names = sorted(available)
    if topics is not None:
        names = []
        for t in topics:
            name = resolve_topic(available, t)
            if name is None:
                raise KeyError(f"topic {t!r} not in bag (has {sorted(available)})")
            names.append(name)
    done: dict[str, tuple[Path, int]] = {}
    for name in names:
        msgtype, _count = available[name]
        exporter = _EXPORTERS.get(msgtype)
        if exporter is None:
            print(f"pt-export: note: skipping {name} [{msgtype}]", file=sys.stderr)
            continue
        path = out_dir / csv_name(name)
        done[name] = (path, exporter(bag, name, path))
    return done


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """Parse the command line."""
    p = argparse.ArgumentParser(prog="pt-export", description="Export a bag's topics to CSV.")
    p.add_argument("bag", help="bag directory")
    p.add_argument("--csv", required=True, metavar="DIR", help="output directory")
    p.add_argument("--topics", nargs="+", default=None, metavar="TOPIC",
                   help="export only these topics (default: all)")
    return p.parse_args(list(argv))


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``pt-export``; return the exit code."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        done = export_bag(args.bag, args.csv, args.topics)
    except KeyboardInterrupt:
        return 130
    except (OSError, KeyError, ValueError) as exc:
        print(f"pt-export: error: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:  # noqa: BLE001 - e.g. rosbags reader errors
        print(f"pt-export: error: cannot read {args.bag}: {exc}", file=sys.stderr)
        return 1
    for topic, (path, n) in done.items():
        print(f"pt-export: {topic} -> {path} ({n} rows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

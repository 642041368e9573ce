"""benchmarks/run.py's summary table, computed from the stored run of record."""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "docs" / "benchmarks" / "run_of_record.json"


def _rows() -> dict:
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import run
    finally:
        sys.path.pop(0)
    record = json.loads(RECORD.read_text())
    rows = run.summary_rows(record)
    assert rows == record["summary"], "run_of_record.json's summary is stale: recompute it"
    return {r["figure"]: r for r in rows}, record


def test_summary_ratios_are_the_figures_of_the_same_run():
    rows, record = _rows()
    loop = record["loop"]
    lock = rows["lockstep Example 1, events"]
    assert lock["value"] == loop["lockstep_ex1_events"]["steps_per_s"]
    assert lock["reference_value"] == loop["pingpong_events"]["round_trips_per_s"]
    assert abs(lock["ratio"] - lock["value"] / lock["reference_value"]) < 1e-12
    assert lock["met"] == (lock["ratio"] >= 0.6)
    rt = rows["realtime_1000hz jitter p99"]
    assert rt["reference_value"] == loop["bare_timer_1000hz"]["jitter_p99_ms"]
    assert rt["met"] == (rt["value"] < 0.3)


def test_every_row_with_a_target_says_met_or_missed():
    rows, _ = _rows()
    for r in rows.values():
        assert (r["target"] != "") == isinstance(r["met"], bool), r

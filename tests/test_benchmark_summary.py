"""benchmarks/run.py's summary table from synthetic figures: ratios, targets, met/MISSED.

The figures are made up here (a benchmark run is too slow for a test, and a stored run
would only be re-read), each chosen on one side of a target, so that every status of the
table is computed, not copied: a target judged on the wrong figure, a comparison with the
wrong sense or a ratio of the wrong pair fails here.  Also: a benchmark script that exits
non-zero (bench_laws.py does when its sympy reference disagrees with pt_core) stops
run.py with that status instead of a table.
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def run():
    """benchmarks/run.py, imported when the first test here runs, not at collection:
    hypothesis draws examples from the constants of the local modules already imported,
    so importing run.py while collecting changes the examples of test_fuzz.py.
    """
    import run as module
    return module


def _law(ntv_us: float) -> dict:
    return {"ntv": {"us": ntv_us}, "smc": {"us": 2.0 * ntv_us},
            "observer": {"us": 10.0 + ntv_us}, "setup_ntv_cold": {"s": 0.005}}


def _realtime(p99_ms: float, missed_fraction: float) -> dict:
    return {"jitter_p99_ms": p99_ms, "missed_fraction": missed_fraction,
            "latency.p50_ms": 0.5, "latency.p99_ms": 0.9}


def _soak(slope: float) -> dict:
    return {"growth_mb": 0.01, "slope_mb_per_10min": slope}


#: Every target met; the tests below move one figure across its target at a time.
MET = {
    "laws": {
        "laws": {str(n): _law(float(n)) for n in (2, 3, 5, 8, 10)},
        "sympy": [{"n": 2, "ours_us": 1.0, "sympy_us": 2.0, "ratio": 0.55},
                  {"n": 3, "ours_us": 2.0, "sympy_us": 20.0, "ratio": 0.09}],
        "growth": {"ntv": 2.0},
        "batch": {"n_traj": 100, "batch_traj_steps_per_s": 5e6, "single_traj_steps_per_s": 5e4},
    },
    "loop": {
        "pingpong_events": {"round_trips_per_s": 4000.0},
        "pingpong_single_threaded": {"round_trips_per_s": 3000.0},
        "lockstep_ex1_events": {"steps_per_s": 2400.0},
        "lockstep_ex2_events": {"steps_per_s": 1200.0, "rss_mb_plant": 70.0,
                                "rss_mb_controller": 75.0, "rss_mb_observer": 90.0},
        "lockstep_ex1_single_threaded": {"steps_per_s": 2000.0},
        "lockstep_ex2_single_threaded": {"steps_per_s": 1000.0},
        "pingpong_events_best_effort": {"round_trips_per_s": 4100.0},
        "lockstep_ex1_events_best_effort": {"steps_per_s": 2500.0},
        "realtime_500hz": _realtime(0.5, 0.01),
        "bare_timer_500hz": _realtime(0.2, 0.001),
        "realtime_1000hz": _realtime(0.29, 0.0049),
        "bare_timer_1000hz": _realtime(0.2, 0.004),
        "recorder_1000hz_x2_topics": {"lost": 0},
        "bare_rclpy_node_rss_mb": 60.0,
        "soak_120s": {"plant": _soak(4.9), "controller": _soak(0.0), "recorder": _soak(-1.0),
                      "state_samples_lost": 0},
    },
}


def _rows(run, result: dict) -> dict:
    return {r["figure"]: r for r in run.summary_rows(result)}


def _with(path: str, value) -> dict:
    """A copy of MET with the entry at ``path`` ("loop/lockstep_ex1_events/steps_per_s")
    set to ``value``.
    """
    result = copy.deepcopy(MET)
    *keys, last = path.split("/")
    d = result
    for k in keys:
        d = d[int(k)] if isinstance(d, list) else d[k]
    d[int(last) if isinstance(d, list) else last] = value
    return result


def test_every_target_met_and_every_ratio_from_its_own_pair(run):
    rows = _rows(run, MET)
    targeted = {f: r for f, r in rows.items() if r["target"]}
    assert len(targeted) == 17
    assert all(r["met"] is True for r in targeted.values()), targeted
    assert all(r["met"] is None for r in rows.values() if not r["target"])
    lock = rows["lockstep Example 1, events"]
    assert (lock["value"], lock["reference_value"]) == (2400.0, 4000.0)
    assert lock["ratio"] == pytest.approx(0.6, rel=1e-15)
    single = rows["lockstep Example 2, single_threaded"]        # its own executor's ping-pong
    assert single["ratio"] == pytest.approx(1000.0 / 3000.0, rel=1e-15)
    rss = rows["RSS observer after start-up"]
    assert rss["ratio"] == pytest.approx(1.5, rel=1e-15) and rss["met"] is True  # <= 1.5
    # the sympy rows show the paired median ratio they are judged on, not ours / sympy
    n2 = rows["NTV law n=2 (interleaved)"]
    assert (n2["value"], n2["reference_value"], n2["ratio"]) == (1.0, 2.0, 0.55)
    assert rows["NTV law n=5"]["value"] == 5.0 and rows["NTV law n=5"]["ratio"] is None
    missed = rows["realtime_1000hz missed periods"]
    assert missed["value"] == pytest.approx(0.49, rel=1e-14)
    assert missed["reference_value"] == pytest.approx(0.4)
    assert missed["ratio"] == pytest.approx(0.0049 / 0.004, rel=1e-14)   # the pair's
    assert rows["realtime_500hz jitter p99"]["target"] == ""       # only 1 kHz is judged


@pytest.mark.parametrize("path, value, figure", [
    ("laws/sympy/1/ours_us", 5.5, "NTV law n=3 (interleaved)"),     # > 5 us, as shown
    ("laws/sympy/1/ratio", 1.0, "NTV law n=3 (interleaved)"),       # ratio < 1 strict
    ("laws/laws/10/ntv/us", 300.0, "NTV law n=10"),                  # < 300 us strict
    ("laws/laws/10/setup_ntv_cold/s", 1.0, "NTV set-up n=10"),
    ("laws/growth/ntv", 3.01, "growth of the NTV law in n"),
    ("loop/lockstep_ex1_events/steps_per_s", 2399.0, "lockstep Example 1, events"),
    ("loop/realtime_1000hz/jitter_p99_ms", 0.301, "realtime_1000hz jitter p99"),  # > 1.5x
    ("loop/realtime_1000hz/missed_fraction", 0.00601, "realtime_1000hz missed periods"),
    ("loop/realtime_1000hz/latency.p99_ms", 1.0, "realtime_1000hz latency p99"),  # < 1 ms
    ("loop/recorder_1000hz_x2_topics/lost", 1, "recorder_1000hz_x2_topics lost"),
    ("loop/lockstep_ex2_events/rss_mb_plant", 90.1, "RSS plant after start-up"),
    ("loop/soak_120s/controller/slope_mb_per_10min", 5.0, "soak 120 s: controller RSS growth"),
    ("loop/soak_120s/state_samples_lost", 2, "soak 120 s: state samples lost by the recorder"),
])
def test_one_figure_across_its_target_is_missed_and_printed_so(path, value, figure, capsys,
                                                              run):
    rows = _rows(run, _with(path, value))
    assert rows[figure]["met"] is False
    assert [f for f, r in rows.items() if r["met"] is False] == [figure]
    run.print_table(list(rows.values()))
    lines = capsys.readouterr().out.splitlines()
    row = [ln for ln in lines if ln.startswith(figure + " ")]
    assert len(row) == 1 and row[0].endswith("MISSED"), lines
    assert sum(ln.endswith("MISSED") for ln in lines) == 1
    assert sum(ln.endswith(" met") for ln in lines) == 16


def test_a_failing_benchmark_stops_run_with_its_status(tmp_path, run):
    failing = tmp_path / "bench_fails.py"
    failing.write_text("import sys\nprint('sympy reference and pt_core disagree', "
                       "file=sys.stderr)\nsys.exit(3)\n")
    with pytest.raises(SystemExit) as info:
        run._run(str(failing), quick=True)
    assert "exited with status 3" in str(info.value.code)
    assert "sympy reference and pt_core disagree" in str(info.value.code)
    ok = tmp_path / "bench_ok.py"
    ok.write_text("print('progress line')\nprint('{\"figure\": 1.5}')\n")
    assert run._run(str(ok), quick=True) == {"figure": 1.5}


def _case(norm: float, matched: int, latency_p99: float = 0.9) -> dict:
    """bench_realtime.py's summary of a case: each figure's median, min and max."""
    def fig(v):
        return {"median": v, "min": 0.5 * v, "max": 2.0 * v, "n": 5}
    return {"summary": {"norm_x_at_tp": fig(norm), "matched": fig(matched),
                        "samples": fig(6501), "latency.p99_ms": fig(latency_p99)}}


#: MET with the real-time figures (bench_realtime.py, the composed loop), every target met.
MET_RT = copy.deepcopy(MET)
MET_RT["realtime"] = {"ex1_auto_input": _case(1e-8, 6400), "ex1_none_input": _case(1e-6, 6300),
                      "ex1_auto_fifo50": _case(1e-9, 6450), "ex1_none_fifo50": _case(1e-9, 6440),
                      # Example 2's defaults are no compensation: its case is its reference
                      "ex2_none_composed": _case(1e-3, 6200, 0.99),
                      "ex2_none_composed_fifo50": _case(1e-4, 6500)}
MET_RT["loop"]["realtime_1000hz"] = _realtime(0.24, 0.0048) | {
    "ratio_to_bare": {"jitter_p99_ms": {"median": 1.5, "min": 1.1, "max": 2.0, "n": 5},
                      "missed_fraction": {"median": 1.2, "min": 0.9, "max": 1.6, "n": 5}},
    "spread": {"jitter_p99_ms": [0.2, 0.3]}}
MET_RT["loop"]["bare_timer_1000hz"] = _realtime(0.2, 0.004)
MET_RT["loop"]["lockstep_ex1_events_composed"] = {
    "steps_per_s": 6000.0, "pingpong_events": {"round_trips_per_s": 4100.0},
    "ratio_to_pingpong_same_executor": {"median": 1.5, "min": 1.4, "max": 1.7, "n": 3}}

ACCURACY_ROWS = {"realtime Example 1 norm_x_at_tp", "realtime Example 2 norm_x_at_tp",
                 "realtime Example 1 norm_x_at_tp, sched_priority 50",
                 "realtime Example 2 norm_x_at_tp, sched_priority 50"}


def test_realtime_rows_medians_references_and_paired_ratios(run):
    rows = _rows(run, MET_RT)
    new = {f: r for f, r in rows.items() if f not in _rows(run, MET)}
    assert {f for f, r in new.items() if r["target"]} == ACCURACY_ROWS | {
        "realtime Example 2 composed latency p99", "composed lockstep Example 1"}
    assert all(r["met"] is True for r in rows.values() if r["target"]), rows
    ex1 = rows["realtime Example 1 norm_x_at_tp"]
    assert (ex1["value"], ex1["reference_value"]) == (1e-8, 1e-6)
    assert ex1["spread"] == (0.5e-8, 2e-8) and ex1["reference_spread"] == (0.5e-6, 2e-6)
    ex2 = rows["realtime Example 2 norm_x_at_tp"]
    assert (ex2["value"], ex2["reference_value"], ex2["ratio"]) == (1e-3, 1e-3, 1.0)
    assert rows["realtime Example 2 matched samples"]["value"] == 6200
    assert rows["realtime Example 2 matched samples"]["reference_value"] == 6200
    assert rows["realtime Example 2 matched samples, sched_priority 50"]["value"] == 6500
    # the timer rows are judged on the median of the paired ratios, not on the medians'
    jit = rows["realtime_1000hz jitter p99"]
    assert jit["ratio"] == 1.5 and jit["value"] == 0.24 and jit["spread"] == (0.2, 0.3)
    assert rows["composed lockstep Example 1"]["ratio"] == 1.5
    assert rows["composed lockstep Example 1"]["reference_value"] == 4100.0


@pytest.mark.parametrize("path, value, figure", [
    ("realtime/ex1_auto_input/summary/norm_x_at_tp/median", 1.01e-8,
     "realtime Example 1 norm_x_at_tp"),
    ("realtime/ex1_auto_fifo50/summary/norm_x_at_tp/median", 1.01e-9,   # over its reference
     "realtime Example 1 norm_x_at_tp, sched_priority 50"),
    ("realtime/ex2_none_composed/summary/norm_x_at_tp/median", 1.01e-3,
     "realtime Example 2 norm_x_at_tp"),
    ("realtime/ex2_none_composed_fifo50/summary/norm_x_at_tp/median", 1.01e-4,
     "realtime Example 2 norm_x_at_tp, sched_priority 50"),
    ("realtime/ex2_none_composed/summary/latency.p99_ms/median", 1.0,
     "realtime Example 2 composed latency p99"),
    ("loop/realtime_1000hz/ratio_to_bare/jitter_p99_ms/median", 1.51,
     "realtime_1000hz jitter p99"),
    ("loop/realtime_1000hz/ratio_to_bare/missed_fraction/median", 1.51,
     "realtime_1000hz missed periods"),
    ("loop/lockstep_ex1_events_composed/ratio_to_pingpong_same_executor/median", 1.49,
     "composed lockstep Example 1"),
])
def test_realtime_figure_across_its_target_is_missed(path, value, figure, run):
    result = copy.deepcopy(MET_RT)
    *keys, last = path.split("/")
    d = result
    for k in keys:
        d = d[k]
    d[last] = value
    rows = _rows(run, result)
    assert [f for f, r in rows.items() if r["met"] is False] == [figure]


def test_the_targets_are_stated_once_and_the_docs_copy_is_current(run):
    """docs/BENCHMARKS.md's table is benchmarks/targets.py's (the table run.py judges with),
    and every target the docs' summary names is one of it.
    """
    import re
    targets = sys.modules[run.TARGETS["ntv_n3_us"].__module__]
    doc = (ROOT / "docs" / "BENCHMARKS.md").read_text()
    assert targets.render(doc) == doc, "run: python benchmarks/targets.py --write"
    summary = doc[doc.index("## Summary"):doc.index("## 1.")]
    rows = [line.split("|") for line in summary.splitlines() if line.startswith("| ")]
    assert rows[0][3].strip() == "targets"
    named = {key for row in rows[1:] for key in re.findall(r"`([a-z0-9_]+)`", row[3])}
    assert named and named <= set(targets.TARGETS), named - set(targets.TARGETS)

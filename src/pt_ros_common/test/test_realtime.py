"""pt_ros_common.realtime: SCHED_FIFO for a process or a thread, the deadline clock, the
hand-over of a value between threads, the wall-clock catch-up of a simulator.

No timing is asserted beyond what a loaded machine holds: a deadline clock never wakes
before its deadline (exact), counts what it skipped, and stops; how close to the deadline
it wakes is the benchmark's (benchmarks/bench_loop.py, docs/BENCHMARKS.md).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time

import pytest

from pt_ros_common.realtime import (SLEEPERS, DeadlineClock, Latest, WallClockSync,
                                    set_fifo_priority, set_thread_fifo_priority)

PERIOD = 2e-3


@pytest.mark.parametrize("priority", [0, -1, 100])
def test_priority_out_of_range_is_rejected(priority):
    with pytest.raises(ValueError, match="sched_priority"):
        set_fifo_priority(priority)
    with pytest.raises(ValueError, match="sched_priority"):
        set_thread_fifo_priority(priority)
    if priority:
        with pytest.raises(ValueError, match="sched_priority"):
            DeadlineClock(PERIOD, lambda k, now: None, priority=priority)


def test_all_threads_of_a_process_move_to_fifo_or_the_refusal_is_reported():
    """In a child process (never the test runner): start two threads, then ask for FIFO 7."""
    code = """
import json, os, threading
from pt_ros_common.realtime import set_fifo_priority
ev = threading.Event()
ts = [threading.Thread(target=ev.wait) for _ in range(2)]
[t.start() for t in ts]
changed, error = set_fifo_priority(7)
tids = [int(t) for t in os.listdir("/proc/self/task")]
pol = sorted({os.sched_getscheduler(t) for t in tids})
print(json.dumps({"changed": changed, "threads": len(tids), "policies": pol, "error": error}))
ev.set()
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)), timeout=60)
    got = json.loads(out.stdout)
    if got["error"] is None:
        assert got["changed"] == got["threads"] >= 3 and got["policies"] == [os.SCHED_FIFO]
    else:
        assert "refused" in got["error"] and "CAP_SYS_NICE" in got["error"]
        assert os.SCHED_FIFO not in got["policies"]


def _wait(cond, what: str, timeout: float = 30.0) -> None:
    end = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < end, f"no {what} within {timeout} s"
        time.sleep(PERIOD)


def _run_clock(n: int, **kw) -> tuple[DeadlineClock, list]:
    """A clock at PERIOD until it ticked ``n`` times, stopped."""
    ticks: list = []
    clock = DeadlineClock(PERIOD, lambda k, now: ticks.append((k, now)), **kw)
    clock.start()
    _wait(lambda: len(ticks) >= n, f"{n} ticks")
    assert clock.stop()
    return clock, ticks


@pytest.mark.parametrize("sleeper", SLEEPERS)
def test_clock_ticks_never_before_their_deadline_and_counts_what_it_skipped(sleeper):
    clock, ticks = _run_clock(100, sleeper=sleeper)
    assert clock.errors == 0 and not clock.running
    ks = [k for k, _ in ticks]
    assert ks == sorted(set(ks))                                # increasing, each once
    assert clock.ticks == len(ticks)
    assert ks[-1] + 1 == clock.ticks + clock.skipped            # every deadline: ticked or skipped
    for k, now in ticks:                                        # absolute deadlines: never early
        assert now >= clock.start_time + (k + 1) * PERIOD - 1e-9


def test_a_late_tick_skips_the_deadlines_it_missed_instead_of_firing_them_back_to_back():
    seen: list = []

    def tick(k, now):
        seen.append(k)
        if len(seen) == 2:
            time.sleep(3.5 * PERIOD)     # this tick overruns three and a half periods

    clock = DeadlineClock(PERIOD, tick)
    clock.start()
    _wait(lambda: len(seen) >= 4, "4 ticks")
    clock.stop()
    # it returned 3.5 periods after its deadline at the earliest: the next two deadlines
    # passed meanwhile and are skipped, the next tick is the one of the third
    assert seen[2] - seen[1] >= 3 and clock.skipped >= 2


def test_stop_ends_the_ticks_and_the_clock_restarts():
    clock, ticks = _run_clock(5)
    n = len(ticks)
    time.sleep(5 * PERIOD)
    assert len(ticks) == n and not clock.running               # nothing after stop()
    clock.start()
    _wait(lambda: len(ticks) > n, "tick after the restart")
    assert clock.running and clock.stop()
    with pytest.raises(ValueError, match="period"):
        DeadlineClock(0.0, lambda k, now: None)
    with pytest.raises(ValueError, match="sleeper"):
        DeadlineClock(PERIOD, lambda k, now: None, sleeper="busy")


def test_stop_from_a_tick_and_a_raising_tick_do_not_end_the_process():
    errors: list = []
    calls: list = []

    def tick(k, now):
        calls.append(k)
        if len(calls) == 1:
            raise RuntimeError("boom")
        if len(calls) == 3:
            clock.stop()                 # from the clock's own thread: after this tick

    clock = DeadlineClock(PERIOD, tick, on_error=errors.append)
    clock.start()
    _wait(lambda: not clock.running, "end of the clock")
    assert len(calls) == 3
    assert clock.errors == 1 and isinstance(errors[0], RuntimeError)


def test_clock_thread_runs_at_its_priority_or_says_why_not():
    policies: list = []
    clock = DeadlineClock(PERIOD, lambda k, now: policies.append(
        os.sched_getscheduler(0)), priority=11, name="pt_test_clock")
    clock.start()
    _wait(lambda: bool(policies), "tick")
    names = {th.name for th in threading.enumerate()}
    clock.stop()
    assert "pt_test_clock" in names
    if clock.priority_error is None:
        assert policies[0] == os.SCHED_FIFO
    else:
        assert "CAP_SYS_NICE" in clock.priority_error and policies[0] != os.SCHED_FIFO


def test_latest_hands_over_whole_values_between_threads():
    """A clock's thread reads what the main thread writes as fast as it can: every value it
    sees is one that was put, whole, and never older than one it saw before.
    """
    box = Latest((0, 0.0))
    seen: list = []
    clock = DeadlineClock(5e-4, lambda k, now: seen.append(box.get()))
    clock.start()
    i = 0
    end = time.monotonic() + 0.2
    while time.monotonic() < end or len(seen) < 10:
        i += 1
        box.put((i, i * 0.5))
    clock.stop()
    assert all(u == j * 0.5 for j, u in seen)
    assert [j for j, _ in seen] == sorted(j for j, _ in seen)
    assert box.get() == (i, i * 0.5)


def test_wall_clock_sync_catches_up_late_ticks_and_rephases_a_jump():
    dt = 1e-3
    sync = WallClockSync(dt, max_gap=0.1)
    assert sync.catch_up(0, 100.0) == 0                  # the first tick fixes wall0
    assert sync.catch_up(1, 100.0 + 1.4e-3) == 0         # jitter under a period
    assert sync.catch_up(2, 100.0 + 4.7e-3) == 2         # due: sample 4; 2 to integrate
    sync.integrated(2)
    assert sync.catch_up(5, 100.0 + 4.4e-3) == WallClockSync.EARLY   # back-to-back tick
    assert sync.catch_up(5, 100.0 + 5.0e-3) == 0
    assert sync.catch_up(6, 100.0 + 0.5) == 0            # 0.494 s late: a jump, re-phased
    assert sync.wall0 == pytest.approx(100.0 + 0.5 - 6 * dt)
    assert sync.catch_up(7, 100.0 + 0.501) == 0
    assert (sync.caught_up, sync.catch_ups, sync.early_ticks, sync.clock_jumps) == (2, 1, 1, 1)
    assert dict(sync.values())["timer.caught_up_periods"] == 2
    sync.rephase()
    assert sync.catch_up(7, 300.0) == 0 and sync.wall0 == pytest.approx(300.0 - 7 * dt)
    sync.reset()
    assert (sync.wall0, sync.caught_up, sync.clock_jumps) == (None, 0, 0)
    with pytest.raises(ValueError, match="dt"):
        WallClockSync(0.0)

"""set_fifo_priority: range checking, and its effect in a separate process."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from pt_ros_common.realtime import set_fifo_priority


@pytest.mark.parametrize("priority", [0, -1, 100])
def test_priority_out_of_range_is_rejected(priority):
    with pytest.raises(ValueError, match="sched_priority"):
        set_fifo_priority(priority)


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

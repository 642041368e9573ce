"""The real ``ros2`` command line in tests: what a Jazzy user types, on the test's own domain.

``ros2`` comes from a Jazzy install or from the ros2cli kit in ``../shared/ros2cli``
(``.ci/run`` installs it into the venv and sets ``PT_REQUIRE_ROS2_CLI=1``, which turns a
missing CLI into a failure).  Without it the tests that need it skip and say why.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import time
from typing import Callable, Optional

import pytest

from ros_harness import RosTestEnv, start_process

ROS2 = shutil.which("ros2")
REQUIRED = os.environ.get("PT_REQUIRE_ROS2_CLI") == "1"
MISSING = ("the ros2 CLI is not on PATH: install it with ../shared/ros2cli/install.sh .venv "
           "(what .ci/run does) or source /opt/ros/jazzy/setup.bash")

#: A log line of Fast DDS itself (``2026-12-17 16:10:06.375 [RTPS_TRANSPORT_SHM Error] ...``,
#: in colour): the middleware's word on the machine, not the command's answer.  A CI run's
#: ``ros2 param set`` printed one above "Set parameter successful" (a shared-memory port
#: file of another graph on the machine was locked; Fast DDS went on without it).
FASTDDS_LOG = re.compile(r"^\d{4}-\d\d-\d\d \d\d:\d\d:\d\d\.\d+ \[\w+ (Error|Warning|Info)\]")
ANSI = re.compile(r"\x1b\[[0-9;]*m")


def without_middleware_log(text: str) -> tuple[str, list[str]]:
    """``text`` without Fast DDS's own log lines, and those lines (colour codes removed)."""
    kept, log = [], []
    for line in text.splitlines(keepends=True):
        plain = ANSI.sub("", line).rstrip("\n")
        if FASTDDS_LOG.match(plain):
            log.append(plain)
        else:
            kept.append(line)
    return "".join(kept), log


#: Words that must never appear in a node's or the launch's output.
CRASH_WORDS = ("Traceback", "Exception in", "[FATAL]", "process has died")


def require_cli() -> str:
    """The path of ``ros2``; skip (or fail, under ``PT_REQUIRE_ROS2_CLI=1``) without it."""
    if ROS2 is None:
        if REQUIRED:
            pytest.fail(MISSING)
        pytest.skip(MISSING)
    return ROS2


class Cli:
    """``ros2`` commands and ``ros2 launch`` runs in one :class:`RosTestEnv`'s domain."""

    def __init__(self, ros: RosTestEnv) -> None:
        self.ros = ros
        self.exe = require_cli()
        self.launches: list[subprocess.Popen] = []

    #: What ``ros2`` answers before its discovery has caught up (kit README).
    NOT_YET = ("Node not found", "does not appear to be published yet")

    #: The verbs that take ``--no-daemon``.  A ``ros2 daemon`` is one per domain id on the
    #: machine (TCP port 11511 + id), outlives the test that spawned it and answers from
    #: its own discovery: two CI runs got "Node not found" from it for 6 s and a
    #: ``node list`` without /plant, on a graph the probe saw whole.  Without the daemon each
    #: command discovers the test's graph itself, as the daemon would on a quiet machine.
    GRAPH_VERBS = {("lifecycle", "get"), ("lifecycle", "set"), ("node", "list"),
                   ("node", "info"), ("param", "describe"), ("param", "dump"),
                   ("param", "get"), ("param", "list"), ("param", "set"),
                   ("topic", "echo"), ("topic", "list"), ("topic", "info")}

    #: ``--spin-time`` (s) of each attempt: how long a command discovers before it looks.
    #: The upstream 0.5 s was too short while a lockstep loop kept both cores busy: a CI
    #: run got "Node not found" four times in a row at 0.5 s.
    SPIN_TIMES = (1.0, 3.0, 6.0, 10.0)

    def run(self, *args: str, timeout: float = 60.0, retry: bool = True,
            until: Optional[Callable[[str], bool]] = None) -> subprocess.CompletedProcess:
        """``ros2 ARGS...`` (``--no-daemon`` and a growing ``--spin-time`` for
        :attr:`GRAPH_VERBS`); retried (4 times) while the command does not see the node or
        topic yet, or while ``until(stdout)`` is false.  Fast DDS's own log lines are taken
        out of ``stdout`` and ``stderr`` (:func:`without_middleware_log`) and printed, so a
        failing test shows them.
        """
        graph = tuple(args[:2]) in self.GRAPH_VERBS
        for attempt, spin in enumerate(self.SPIN_TIMES):
            cmd = [self.exe, *args[:2], "--no-daemon", "--spin-time", str(spin), *args[2:]] \
                if graph else [self.exe, *args]
            res = subprocess.run(cmd, env=self.ros.env, capture_output=True,
                                 text=True, timeout=timeout)
            for stream in ("stdout", "stderr"):
                text, log = without_middleware_log(getattr(res, stream))
                setattr(res, stream, text)
                for line in log:
                    print(f"ros2 {' '.join(args[:2])}: Fast DDS said on {stream}: {line}")
            text = res.stdout + res.stderr
            seen = not any(w in text for w in self.NOT_YET) and (
                until is None or until(res.stdout))
            if not retry or seen:
                return res
            time.sleep(1.0 + attempt)
        return res

    def launch(self, *args: str, name: str = "launch") -> subprocess.Popen:
        """Start ``ros2 launch pt_bringup pt_control.launch.py ARGS...`` (its own group)."""
        p = start_process(self.ros, [self.exe, "launch", "pt_bringup", "pt_control.launch.py",
                                     *args], name)
        self.launches.append(p)
        return p

    def interrupt(self, p: subprocess.Popen, timeout: float = 20.0) -> tuple[int, float]:
        """Ctrl-C: SIGINT to the launch's process group; ``(exit code, seconds to exit)``."""
        t0 = time.monotonic()
        os.killpg(p.pid, signal.SIGINT)
        try:
            rc = p.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(5)
            raise AssertionError(f"the launch did not end within {timeout} s of SIGINT:\n"
                                 f"{self.ros.log(p)[-4000:]}")
        return rc, time.monotonic() - t0

    def output(self, p: subprocess.Popen) -> str:
        return self.ros.log(p)

    def close(self) -> None:
        for p in self.launches:
            if p.poll() is None:
                try:
                    self.interrupt(p)
                except AssertionError:
                    pass
        subprocess.run([self.exe, "daemon", "stop"], env=self.ros.env, capture_output=True,
                       timeout=30)


def assert_clean(text: str, what: str) -> None:
    """No traceback, no 'Exception in', no died process in ``text``."""
    for word in CRASH_WORDS:
        assert word not in text, f"{what}: {word!r} in the output:\n{text[-4000:]}"


def wait_status(ros: RosTestEnv, status, cond, timeout: float, what: str) -> None:
    """Spin until ``cond(last status data)`` holds for the plant's ``~/status``."""
    ros.spin_until(lambda: len(status) > 0 and cond(status[-1].data), timeout, what)


def started_pids(launch_output: str, executable: str = r"[\w.-]+") -> list[int]:
    """The pids of the processes a launch reports as started (of one ``executable``, e.g.
    ``plant_node``, or all).
    """
    import re
    return [int(m) for m in re.findall(rf"\[{executable}-\d+\]: process started with pid "
                                       r"\[(\d+)\]", launch_output)]

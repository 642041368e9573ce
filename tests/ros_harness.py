"""Start pt_control nodes as separate processes and talk to them over DDS in tests.

Each :class:`RosTestEnv` reserves a ``ROS_DOMAIN_ID`` that no other process on the machine
uses (:func:`pt_ros_common.domain.reserve_domain`: a lock per domain id and a look at the
graph) and uses ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, so tests never hear each other
nor anybody else's graph; it ends only the processes it started, by PID (their own process
groups).  What the benchmarks and the demos use too (the executables, derived parameter
files, samples by time) is in :mod:`pt_ros_common.testing`.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path
from collections.abc import Sequence
from typing import Callable, Optional

import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

from pt_ros_common.dds_profile import ENV as DDS_PROFILE_ENV, use_deep_history
from pt_ros_common.domain import reserve_domain
from pt_ros_common.testing import executable

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "src" / "pt_bringup" / "config"


def default_signals() -> None:
    """In a started process, before it runs: SIGINT and SIGTERM back to their defaults.

    A shell's background job starts with SIGINT ignored, and its children inherit that: a
    suite started so would send Ctrl-C to nodes and launches that never see it (every
    launch test failed so).  A node then installs its own handlers as it always does.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


class RosTestEnv:
    """One test's ROS world: a domain id, started processes and a probe node."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = Path(tmp)
        self.reservation = reserve_domain()
        self.domain = self.reservation.domain
        # the probe can fall far behind a kHz loop on a loaded machine: deep readers (before
        # this process's first participant); the nodes under test keep their own settings
        ours = use_deep_history()
        self.env = dict(os.environ)
        if ours:
            del self.env[DDS_PROFILE_ENV]
        self.env.update(ROS_DOMAIN_ID=str(self.domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                        ROS_HOME=str(self.tmp / "ros_home"), PYTHONUNBUFFERED="1")
        self.procs: list[subprocess.Popen] = []
        self._clients: dict = {}
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=self.domain)
        self.node = Node("test_probe", context=self.ctx)
        # the C++ events executor dispatches callbacks fast enough to see every sample of a
        # kHz lockstep loop even on a loaded machine (SingleThreadedExecutor did not)
        self.executor = EventsExecutor(context=self.ctx)
        self.executor.add_node(self.node)

    # -- processes ---------------------------------------------------------------------
    def start(self, pkg: str, exe: str, params: Optional[str | Path] = None,
              args: tuple[str, ...] = (), name: Optional[str] = None) -> subprocess.Popen:
        """Start a node executable in its own process group; output goes to a log file."""
        cmd = [str(executable(pkg, exe))]
        ros_args = []
        if params is not None:
            ros_args += ["--params-file", str(params)]
        ros_args += list(args)
        if ros_args:
            cmd += ["--ros-args"] + ros_args
        return start_process(self, cmd, name or exe)

    def log(self, p: subprocess.Popen) -> str:
        """What a started process printed so far."""
        return Path(p.log_path).read_text()  # type: ignore[attr-defined]

    def stop(self, p: subprocess.Popen, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Signal a started process (by PID, its group) and wait; SIGKILL on timeout."""
        if p.poll() is None:
            try:
                os.killpg(p.pid, sig)
            except ProcessLookupError:
                pass
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(5)
        return p.returncode

    def close(self) -> None:
        for p in self.procs:
            self.stop(p)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
        self.reservation.release()

    # -- probing -----------------------------------------------------------------------
    def spin_until(self, cond: Callable[[], bool], timeout: float, what: str) -> None:
        """Spin the probe until ``cond()``; fail with ``what`` and the node logs on timeout."""
        end = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > end:
                logs = "\n".join(f"--- {p.args[0]} (rc={p.poll()})\n{self.log(p)[-3000:]}"
                                 for p in self.procs)
                raise AssertionError(f"timeout after {timeout} s waiting for {what}\n{logs}")
            for p in self.procs:
                if p.poll() is not None and p.returncode not in (0, None):
                    raise AssertionError(f"{p.args[0]} exited with {p.returncode}:\n"
                                         f"{self.log(p)[-3000:]}")
            self._spin_burst(cond)

    def _spin_burst(self, cond: Callable[[], bool] | None = None,
                    budget_s: float = 0.05) -> None:
        """Run ready callbacks back to back for up to ``budget_s``, or until ``cond()``."""
        end = time.monotonic() + budget_s
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
            if cond is not None and cond():
                return

    def client(self, srv_type, service: str, timeout: float = 20.0):
        """The probe's client of ``service``, made once, ready and settled
        (:func:`pt_ros_common.services.ready_and_settled`) before its first use.
        """
        from pt_ros_common.services import ready_and_settled
        key = (srv_type, service)
        if key not in self._clients:
            cli = self.node.create_client(srv_type, service)
            self.spin_until(ready_and_settled(cli), timeout + 5.0, f"service {service}")
            self._clients[key] = cli
        return self._clients[key]

    def call(self, srv_type, service: str, request, timeout: float = 20.0):
        """Call ``service`` and return its answer (fail on timeout)."""
        fut = self.client(srv_type, service, timeout).call_async(request)
        self.spin_until(fut.done, timeout, f"answer of {service}")
        return fut.result()

    def call_trigger(self, service: str, timeout: float = 20.0) -> str:
        """Call a std_srvs/Trigger service (e.g. ``/plant/reset``) and return its message."""
        from std_srvs.srv import Trigger
        res = self.call(Trigger, service, Trigger.Request(), timeout)
        assert res.success, res.message
        return res.message

    def transition(self, node: str, transition_id: int, timeout: float = 20.0) -> None:
        """Ask ``node`` (e.g. ``/controller``) for a lifecycle transition
        (``lifecycle_msgs.msg.Transition.TRANSITION_*``) and fail unless it succeeds.
        """
        from lifecycle_msgs.srv import ChangeState
        req = ChangeState.Request()
        req.transition.id = transition_id
        res = self.call(ChangeState, f"{node}/change_state", req, timeout)
        assert res.success, f"transition {transition_id} of {node} refused"

    def wait_matched(self, subs: list, timeout: float = 30.0, settle: float = 1.0) -> None:
        """Wait until every probe subscription is matched with at least one publisher.

        Matching is seen by the reader first; ``settle`` seconds more let every writer
        match the reader too, so that no sample published afterwards is lost.
        """
        self.spin_until(lambda: all(s.get_publisher_count() > 0 for s in subs), timeout,
                        "probe subscriptions to match their publishers")
        end = time.monotonic() + settle
        self.spin_until(lambda: time.monotonic() > end, settle + 5.0, "discovery to settle")

    def collect(self, topic: str, msg_type=Float64MultiArray, depth: int = 10000) -> "_Box":
        """Subscribe and keep every message received on ``topic``.

        The subscription is raw (bytes are stored, deserialised on access) so the probe keeps
        up with a kHz loop; the box has the subscription as attribute ``sub``.
        """
        from pt_ros_common.qos import DATA_QOS
        from rclpy.qos import HistoryPolicy, QoSProfile
        box = _Box(msg_type)
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=depth,
                         reliability=DATA_QOS.reliability, durability=DATA_QOS.durability)
        box.sub = self.node.create_subscription(msg_type, topic, box.append, qos, raw=True)
        return box


class _Box(Sequence):
    """Messages received by a raw subscription, deserialised lazily."""

    sub = None

    def __init__(self, msg_type) -> None:
        self._type = msg_type
        self._raw: list[bytes] = []
        self._cache: dict[int, object] = {}

    def append(self, raw: bytes) -> None:
        self._raw.append(raw)

    def __len__(self) -> int:
        return len(self._raw)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        i = range(len(self._raw))[i]
        if i not in self._cache:
            self._cache[i] = deserialize_message(self._raw[i], self._type)
        return self._cache[i]


def wait_final(env: RosTestEnv, boxes: Sequence, t_end: float, timeout: float = 30.0) -> None:
    """Wait until every box holds the sample stamped ``t_end`` (the episode's last).

    Each topic comes from its own writer, so when one topic's last sample is in, another's
    may still be in flight; samples of one writer arrive in order, so once a topic's final
    sample is there, all its earlier ones are too.
    """
    env.spin_until(lambda: all(any(m.data[0] == t_end for m in b[-50:]) for b in boxes),
                   timeout, f"the samples stamped t = {t_end} on every topic")


def start_robot(env: RosTestEnv, params: Path, sim_args: tuple[str, ...] = ()) -> dict:
    """Start a MuJoCo robot file's nodes: one controller per joint (``-r __ns:=/<joint>``),
    or ``/controller`` for the single joint, the bridge, the simulator (``sim_args``);
    returns the loaded file (:func:`pt_core.robot.load_robot_file`).
    """
    from pt_core.robot import load_robot_file
    robot = load_robot_file(str(params))
    chains = robot["chains"]
    for name in ([] if chains.single else chains.names):
        env.start("pt_controller", "controller_node", params, ("-r", f"__ns:=/{name}"),
                  name=f"controller_{name}")
    if chains.single:
        env.start("pt_controller", "controller_node", params)
    env.start("pt_ros2_control_bridge", "bridge_node", params)
    env.start("pt_mujoco_sim", "mujoco_sim_node", params, sim_args)
    return robot


def start_process(env: RosTestEnv, cmd: list, name: str) -> subprocess.Popen:
    """Start any command (e.g. ``record_node --out BAG``, ``pt-replay BAG ...``) like
    :meth:`RosTestEnv.start`: in ``env``'s domain, its own process group, output to
    ``<tmp>/<name>.log``, ended by ``env.close()`` (by PID) if still running.
    """
    log = open(env.tmp / f"{name}.log", "w")
    p = subprocess.Popen([str(c) for c in cmd], env=env.env, stdout=log,
                         stderr=subprocess.STDOUT, start_new_session=True,
                         preexec_fn=default_signals)
    p.log_path = log.name  # type: ignore[attr-defined]
    env.procs.append(p)
    return p


def wait_exit(env: RosTestEnv, p: subprocess.Popen, timeout: float, what: str) -> int:
    """Spin the probe until process ``p`` (started by ``env``) exits; return its code.

    Fails with the process log on timeout (the process is left to ``env.close()``).
    """
    end = time.monotonic() + timeout
    while p.poll() is None:
        if time.monotonic() > end:
            raise AssertionError(f"timeout after {timeout} s waiting for {what} to exit\n"
                                 f"{env.log(p)[-3000:]}")
        env.executor.spin_once(timeout_sec=0.05)
    return p.returncode


# -- helpers of the fault and bad-input tests (tests/test_faults.py, tests/test_bad_input.py) --

def collect_qos(env: RosTestEnv, topic: str, msg_type=Float64MultiArray,
                reliability: str = "reliable", depth: int = 1000) -> "_Box":
    """Like :meth:`RosTestEnv.collect` with a chosen reliability (``best_effort`` matches a
    best-effort publisher, which a reliable subscription does not).
    """
    from pt_ros_common.qos import data_qos
    from rclpy.qos import QoSProfile
    q = data_qos(reliability)
    qos = QoSProfile(history=q.history, depth=depth, reliability=q.reliability,
                     durability=q.durability)
    box = _Box(msg_type)
    box.sub = env.node.create_subscription(msg_type, topic, box.append, qos, raw=True)
    return box


def spin_for(env: RosTestEnv, seconds: float) -> None:
    """Spin the probe for ``seconds`` of wall time (failing early if a node dies)."""
    end = time.monotonic() + seconds
    env.spin_until(lambda: time.monotonic() > end, seconds + 30.0, f"{seconds} s to pass")


def kill_process(env: RosTestEnv, p: subprocess.Popen, sig: int = signal.SIGKILL,
                 timeout: float = 10.0) -> int:
    """Send ``sig`` (default SIGKILL, ``kill -9``) to one started process by PID, wait for it
    and forget it (so that its exit code does not fail :meth:`RosTestEnv.spin_until`).
    """
    if p.poll() is None:
        os.kill(p.pid, sig)
        p.wait(timeout)
    env.procs.remove(p)
    return p.returncode


def send_signal(p: subprocess.Popen, sig: int) -> None:
    """Send ``sig`` (e.g. SIGSTOP / SIGCONT) to one started process by PID, without waiting."""
    if p.poll() is None:
        os.kill(p.pid, sig)


def alive(env: RosTestEnv) -> list[str]:
    """Names of the started processes that are still running."""
    return [Path(p.args[0]).name for p in env.procs if p.poll() is None]


def diagnostics_of(box: Sequence, node: str) -> list[tuple[int, str, dict[str, str]]]:
    """``(level, message, {key: value})`` of every /diagnostics status of pt_control node
    ``node`` (fully qualified name, e.g. ``/controller``) in a collected box, in order.
    """
    name = f"pt_control: {node}"
    out = []
    for arr in box:
        for st in arr.status:
            if st.name == name:
                level = st.level if isinstance(st.level, int) else ord(st.level)
                out.append((level, st.message, {kv.key: kv.value for kv in st.values}))
    return out


def wait_diagnostics(env: RosTestEnv, box: Sequence, node: str,
                     cond: Callable[[int, str, dict[str, str]], bool], timeout: float,
                     what: str, skip: int = 0) -> tuple[int, str, dict[str, str]]:
    """Spin until a /diagnostics status of ``node`` satisfies ``cond``; return it.

    ``skip``: ignore the first ``skip`` messages of ``box`` (``len(box)`` now: only a report
    published from now on counts).
    """
    seen = [0]
    hit: list = []

    def check() -> bool:
        statuses = diagnostics_of(box[skip:] if skip else box, node)
        for d in statuses[seen[0]:]:
            if cond(*d):
                hit.append(d)
                return True
        seen[0] = len(statuses)
        return False

    env.spin_until(check, timeout, what)
    return hit[0]


def well_formed(msgs: Sequence, labels: Sequence[str], rate_hz: Optional[float] = None
                ) -> list[Float64MultiArray]:
    """The messages of a collected box that follow the wire convention (and, with
    ``rate_hz``, carry a sample time k / rate_hz): what a node's own publisher sent, without
    the malformed or off-sample messages a test injected on the same topic.
    """
    from pt_ros_common.messages import MalformedMessage, parse_array
    out = []
    for m in msgs:
        try:
            t, _ = parse_array(m, labels)
        except MalformedMessage:
            continue
        if rate_hz is not None and round(t * rate_hz) / rate_hz != t:
            continue
        out.append(m)
    return out


def call_trigger_retry(env: RosTestEnv, service: str, attempts: int = 3,
                       timeout: float = 10.0) -> str:
    """:meth:`RosTestEnv.call_trigger` with a fresh client per attempt: after a ``kill -9``
    the dead server lingers in the DDS graph until its lease expires, and a request sent
    while the restarted server is still being discovered can go unanswered.
    """
    for i in range(attempts):
        try:
            return env.call_trigger(service, timeout)
        except AssertionError:
            if i == attempts - 1:
                raise
    raise AssertionError("unreachable")


def raw_array(label: Optional[str], data) -> Float64MultiArray:
    """Any Float64MultiArray, well-formed or not (a test's bad input): one dimension of
    ``label`` over all of ``data``, or no layout at all when ``label`` is None.
    """
    dims = [] if label is None else [MultiArrayDimension(label=label, size=len(data),
                                                         stride=len(data))]
    return Float64MultiArray(layout=MultiArrayLayout(dim=dims, data_offset=0),
                             data=[float(v) for v in data])

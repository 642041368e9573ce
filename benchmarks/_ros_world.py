"""What the ROS benchmarks share: a private ROS domain with node processes and a probe.

Used by ``bench_loop.py`` and ``bench_soak.py`` (neither imports the other's module
for these).  Every :class:`World` and every :func:`own_domain_env` reserves its
``ROS_DOMAIN_ID`` with :func:`pt_ros_common.domain.reserve_domain`, so that benchmark
runs, tests and demos running at the same time never share a domain.  The executables
and the parameter files derived from the shipped ones come from
:mod:`pt_ros_common.testing`, as in the tests.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "src" / "pt_bringup" / "config"


class World:
    """A private ROS domain with processes and an in-process probe.

    Parameters
    ----------
    tmp : pathlib.Path
        Directory for the processes' logs and ``ROS_HOME``.

    Attributes
    ----------
    domain : int
        The reserved ``ROS_DOMAIN_ID`` (released by :meth:`close`).
    env : dict
        Environment of the processes started by :meth:`start`.
    node : rclpy.node.Node
        The probe node, spun by :meth:`spin_for`.
    """

    def __init__(self, tmp: Path) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.tmp = tmp
        from pt_ros_common.domain import reserve_domain
        self.reservation = reserve_domain()
        self.domain = self.reservation.domain
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain),
                        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_HOME=str(tmp / "ros"))
        self.procs: list[subprocess.Popen] = []
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=self.domain)
        self.node = rclpy.create_node("bench", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)

    def start(self, cmd: list[str], name: str) -> subprocess.Popen:
        """Start ``cmd`` in its own session on this domain, output to ``tmp/<name>.log``."""
        p = subprocess.Popen(cmd, env=self.env, stdout=open(self.tmp / f"{name}.log", "w"),
                             stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append(p)
        return p

    def spin_for(self, seconds: float, cond=None) -> None:
        """Spin the probe for ``seconds``, or until ``cond()`` is true."""
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (cond and cond()):
            self.ex.spin_once(timeout_sec=0.02)

    def close(self) -> None:
        """SIGINT every process (SIGKILL after 10 s), shut the probe down, release the domain."""
        import rclpy
        for p in self.procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
        for p in self.procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
        self.reservation.release()


def own_domain_env() -> tuple[object, dict]:
    """A reserved domain and an environment on it (localhost discovery).

    Returns
    -------
    (pt_ros_common.domain reservation, dict)
        Release the reservation (or use it as a context manager) when done.
    """
    from pt_ros_common.domain import reserve_domain
    res = reserve_domain()
    return res, dict(os.environ, ROS_DOMAIN_ID=str(res.domain),
                     ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` so far (``/proc/<pid>/stat``)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rss_mb(pid: int) -> float:
    """Resident memory (VmRSS) of process ``pid`` in MB (NaN if not reported)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def plant_diagnostics(w: World, node: str = "/plant") -> list:
    """Subscribe to /diagnostics; the returned list fills with (stamp_s, {key: value}) of
    the plant (or of the node whose name ends with ``node``).  At 1 Hz this costs the loop
    nothing, unlike a per-step subscription.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    got: list = []

    def on_diag(msg: DiagnosticArray) -> None:
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        for st in msg.status:
            if st.name.endswith(node):
                got.append((stamp, {kv.key: kv.value for kv in st.values}))

    w.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    return got


def lockstep_rate(w: World, diag: list, nodes: dict, seconds: float) -> dict:
    """Steps per second of a running lockstep loop over ``seconds``, from its simulator's
    ``k`` in two of its 1 Hz ``/diagnostics`` reports (``diag``: :func:`plant_diagnostics`),
    and the CPU (cores) of each process of ``nodes`` ({name: Popen}) meanwhile.
    """
    n0 = len(diag)
    w.spin_for(10.0, lambda: len(diag) > n0)
    cpu0 = {n: cpu_s(p.pid) for n, p in nodes.items()}
    c0 = time.monotonic()
    (s0, d0) = diag[-1]
    w.spin_for(seconds)
    n1 = len(diag)
    w.spin_for(10.0, lambda: len(diag) > n1)
    (s1, d1) = diag[-1]
    el = time.monotonic() - c0
    res = {"steps_per_s": (int(d1["k"]) - int(d0["k"])) / (s1 - s0)}
    res.update({f"cpu_{n}": (cpu_s(p.pid) - cpu0[n]) / el for n, p in nodes.items()})
    return res


def report(out: dict, as_json: bool) -> None:
    """Print the figures: one JSON object, or one ``key: value`` line each."""
    if as_json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")

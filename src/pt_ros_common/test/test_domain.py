"""reserve_domain: a domain held by one process is never handed to another; a domain with
foreign nodes on it is skipped, and a user-given one is kept but warned about.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time

import pytest

from pt_ros_common.domain import DomainUnavailable, lock_dir, nodes_on_domain, reserve_domain


@pytest.fixture(autouse=True)
def _private_lock_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("PT_DOMAIN_LOCK_DIR", str(tmp_path / "locks"))


def _holder(domain: int) -> subprocess.Popen:
    """Another process that reserves ``domain`` and keeps it until its stdin closes."""
    code = textwrap.dedent(f"""
        import sys
        from pt_ros_common.domain import reserve_domain
        res = reserve_domain(candidates=[{domain}], probe=lambda d: [])
        print(res.domain, flush=True)
        sys.stdin.read()
    """)
    p = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == str(domain)
    return p


def test_a_domain_locked_by_another_process_is_skipped_and_freed_when_it_exits():
    holder = _holder(7)
    try:
        with pytest.raises(DomainUnavailable, match="locked"):
            reserve_domain(candidates=[7], probe=lambda d: [])
        res = reserve_domain(candidates=[7, 8], probe=lambda d: [])
        assert res.domain == 8 and res.locked
        res.release()
        given = reserve_domain(requested=7, probe=lambda d: [])
        assert given.domain == 7 and not given.locked
        assert any("reserved by another pt_control process" in w for w in given.warnings)
    finally:
        holder.stdin.close()
        holder.wait(10)
    # the kernel released the holder's lock with its process
    assert reserve_domain(candidates=[7], probe=lambda d: []).domain == 7
    assert (lock_dir() / "domain_7.lock").exists()


def test_a_domain_with_foreign_nodes_is_busy():
    res = reserve_domain(candidates=[3, 4], probe=lambda d: ["/plant"] if d == 3 else [])
    assert res.domain == 4
    res.release()
    with pytest.raises(DomainUnavailable, match="1 had foreign nodes"):
        reserve_domain(candidates=[3], probe=lambda d: ["/plant"])
    given = reserve_domain(requested=3, probe=lambda d: ["/plant", "/controller"])
    assert given.locked
    assert given.warnings == ["ROS_DOMAIN_ID=3 already has nodes on it: /plant, /controller"]


def test_the_graph_probe_sees_a_real_node_of_another_process():
    """nodes_on_domain against a live rclpy node in a separate process (real DDS)."""
    free = reserve_domain()   # a domain nobody uses, probed for real
    try:
        # (another graph that takes no lock, e.g. one in a container, may start on it any
        # time: only the intruder's own presence is asserted)
        assert "/intruder" not in nodes_on_domain(free.domain)
        code = ("import rclpy, sys; rclpy.init(domain_id=int(sys.argv[1])); "
                "n = rclpy.create_node('intruder'); print('up', flush=True); sys.stdin.read()")
        p = subprocess.Popen([sys.executable, "-c", code, str(free.domain)],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        try:
            assert p.stdout.readline().strip() == "up"
            # the probe returns what it found first: a node of another graph (or of an
            # earlier test of this process, whose rclpy context lingers until collected)
            # may come before the intruder, so probe again until it shows
            seen: list = []
            end = time.monotonic() + 20.0
            while "/intruder" not in seen and time.monotonic() < end:
                seen = nodes_on_domain(free.domain, probe_s=5.0)
            assert "/intruder" in seen, seen
        finally:
            p.stdin.close()
            p.wait(10)
    finally:
        free.release()

"""A ROS graph of one's own: reserve a ``ROS_DOMAIN_ID`` that nobody else on this machine uses.

Two pt_control runs on one domain hear each other: a plant integrates the other graph's
controls (the layout label ``t,u`` is the same for every order) and every result is wrong.
The demo, the test harness and the benchmarks therefore take a domain through
:func:`reserve_domain`:

1. **a lock per domain id**: an exclusive ``flock`` on ``<lock dir>/domain_<id>.lock``
   (``PT_DOMAIN_LOCK_DIR``, default ``/tmp/ros_domain_locks``), held by the reserving process
   and released by the kernel when it exits, however it exits (``kill -9`` included);
2. **a look at the graph**: a short-lived probe participant joins the domain with localhost
   discovery and lists the ROS nodes it discovers within ``probe_s``; a domain with any node
   on it is busy, whoever runs it (processes that do not use these locks included).

A ``ROS_DOMAIN_ID`` given by the user is respected: it is locked if it can be, and the same
check warns (:attr:`DomainReservation.warnings`) when another pt_control process holds it or
nodes already run on it.  Later intruders are the nodes' own business (see
``docs/RELIABILITY.md``, "foreign publisher").

Only the ids that are safe for DDS on Linux are used (1-101 and 215-232: their ports stay
clear of the kernel's ephemeral range).
"""

from __future__ import annotations

import errno
import fcntl
import os
import random
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Optional

__all__ = ["SAFE_DOMAINS", "DomainReservation", "DomainUnavailable", "reserve_domain",
           "lock_dir", "nodes_on_domain"]

#: Domain ids whose RTPS ports stay out of Linux's ephemeral range (ROS 2 docs, "Domain ID").
SAFE_DOMAINS: tuple[int, ...] = tuple(range(1, 102)) + tuple(range(215, 233))


class DomainUnavailable(RuntimeError):
    """Every candidate domain is locked or has nodes on it."""


def lock_dir() -> Path:
    """Directory of the per-domain lock files (``PT_DOMAIN_LOCK_DIR`` or /tmp/ros_domain_locks)."""
    return Path(os.environ.get("PT_DOMAIN_LOCK_DIR", "/tmp/ros_domain_locks"))


@dataclass
class DomainReservation:
    """A domain id, its lock (if held) and what the check found.

    Attributes
    ----------
    domain : int
    locked : bool
        Whether this process holds the domain's lock (always, for an automatic choice).
    warnings : list of str
        Why a user-given domain may be shared (empty when it looked free).
    """

    domain: int
    locked: bool
    warnings: list[str] = field(default_factory=list)
    _fd: Optional[int] = None

    def release(self) -> None:
        """Give the domain back (also done by the kernel when the process exits)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
            self.locked = False

    def __enter__(self) -> "DomainReservation":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def _try_lock(domain: int) -> Optional[int]:
    """An fd holding the domain's exclusive lock, or None when another process holds it."""
    d = lock_dir()
    d.mkdir(parents=True, exist_ok=True)
    try:
        os.chmod(d, 0o1777)   # shared by every user of the machine, like /tmp
    except PermissionError:
        pass
    path = d / f"domain_{domain}.lock"
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)   # close-on-exec: children do not hold it
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        os.close(fd)
        if exc.errno in (errno.EAGAIN, errno.EACCES):
            return None
        raise
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    return fd


def nodes_on_domain(domain: int, probe_s: float = 0.6) -> list[str]:
    """Fully qualified names of the ROS nodes discovered on ``domain`` within ``probe_s``.

    A probe participant (localhost discovery, as every pt_control run uses) joins the domain
    and leaves again; its own node is not listed.  Discovery announcements are repeated at
    start-up every 0.1 s, so a running participant is normally seen within a few tenths of
    a second.
    """
    import rclpy
    from rclpy.context import Context

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node(f"pt_domain_probe_{os.getpid()}", context=ctx,
                                 enable_rosout=False, start_parameter_services=False)
        try:
            me = node.get_fully_qualified_name()
            end = time.monotonic() + probe_s
            found: set[str] = set()
            while time.monotonic() < end:
                time.sleep(0.05)
                for name, ns in node.get_node_names_and_namespaces():
                    fq = (ns.rstrip("/") + "/" + name) if ns else "/" + name
                    if fq != me:
                        found.add(fq)
                if found:
                    break
            return sorted(found)
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def reserve_domain(requested: Optional[int] = None, candidates: Iterable[int] = SAFE_DOMAINS,
                   probe: Callable[[int], list[str]] = nodes_on_domain,
                   seed: Optional[int] = None) -> DomainReservation:
    """Reserve a domain for one run.

    Parameters
    ----------
    requested : int, optional
        A domain the user chose (``ROS_DOMAIN_ID``): used whatever the check finds, locked if
        possible, with :attr:`DomainReservation.warnings` saying why it may be shared.
    candidates : iterable of int
        Where to look for a free domain (tried in a random order).
    probe : callable
        ``probe(domain) -> [node names]``, :func:`nodes_on_domain` by default.
    seed : int, optional
        Seed of the order in which candidates are tried.

    Raises
    ------
    DomainUnavailable
        When no candidate is free.
    """
    if requested is not None:
        fd = _try_lock(requested)
        res = DomainReservation(requested, fd is not None, _fd=fd)
        if fd is None:
            res.warnings.append(f"ROS_DOMAIN_ID={requested} is reserved by another pt_control "
                                f"process (lock in {lock_dir()})")
        nodes = probe(requested)
        if nodes:
            res.warnings.append(f"ROS_DOMAIN_ID={requested} already has nodes on it: "
                                f"{', '.join(nodes[:8])}")
        return res
    order = list(candidates)
    random.Random(os.getpid() if seed is None else seed).shuffle(order)
    busy = 0
    for domain in order:
        fd = _try_lock(domain)
        if fd is None:
            continue
        if probe(domain):
            os.close(fd)   # someone outside the locks uses it
            busy += 1
            continue
        return DomainReservation(domain, True, _fd=fd)
    raise DomainUnavailable(f"no free ROS domain among {len(order)} candidates "
                            f"({busy} had foreign nodes, the rest are locked in {lock_dir()})")


def main(argv: Optional[list[str]] = None) -> int:
    """``python -m pt_ros_common.domain CMD [ARGS...]``: run CMD on a reserved domain.

    Reserves a domain (the user's ``ROS_DOMAIN_ID`` if set, with its warnings on stderr),
    runs CMD with ``ROS_DOMAIN_ID`` and localhost discovery set, holds the lock until CMD
    exits, and exits with CMD's code.
    """
    import subprocess
    import sys

    args = sys.argv[1:] if argv is None else argv
    if not args or args[0] in ("-h", "--help"):
        print(main.__doc__)
        return 0 if args else 2
    given = os.environ.get("ROS_DOMAIN_ID")
    res = reserve_domain(int(given) if given else None)
    for w in res.warnings:
        print(f"pt_ros_common.domain: warning: {w}", file=sys.stderr)
    env = dict(os.environ, ROS_DOMAIN_ID=str(res.domain))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    with res:
        try:
            return subprocess.call(args, env=env)
        except KeyboardInterrupt:
            return 130


if __name__ == "__main__":
    raise SystemExit(main())

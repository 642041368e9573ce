"""Real-time scheduling of a node process (the ``sched_priority`` parameter)."""

from __future__ import annotations

import os

__all__ = ["set_fifo_priority"]


def set_fifo_priority(priority: int) -> tuple[int, str | None]:
    """Put every thread of this process under SCHED_FIFO at ``priority`` (1-99).

    Threads started later by these threads inherit the policy.  Needs
    CAP_SYS_NICE (or root); on refusal it stops at the first thread refused
    (the kernel grants all or none for one process, so in practice none is
    changed) and returns the reason, so that the node can warn and go on
    with the default scheduling.

    Returns
    -------
    (changed, error) : (int, str or None)
        Number of threads moved to SCHED_FIFO, and the first error, if any.
    """
    if not 1 <= int(priority) <= 99:
        raise ValueError(f"sched_priority: {priority} is not in 1..99")
    param = os.sched_param(int(priority))
    changed = 0
    done: set[int] = set()
    while True:   # again until no thread is new: one may start while the others are moved
        new = {int(t) for t in os.listdir("/proc/self/task")} - done
        if not new:
            return changed, None
        for tid in sorted(new):
            done.add(tid)
            try:
                os.sched_setscheduler(tid, os.SCHED_FIFO, param)
                changed += 1
            except ProcessLookupError:
                continue   # the thread ended meanwhile
            except OSError as exc:
                return changed, (f"SCHED_FIFO {priority} refused: {exc.strerror} "
                                 "(needs CAP_SYS_NICE)")

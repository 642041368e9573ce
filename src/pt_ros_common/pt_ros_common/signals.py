"""SIGINT and SIGTERM end a pt_control process cleanly, whenever they arrive.

rclpy's own signal handler shuts the context down at once, while callbacks may still run:
a callback that publishes then fails on a dead context (``Exception in 'subscriptions'
callback``), which looks like a crash.  Instead, importing this module (the first import
of every node module, before numpy and rclpy load) installs a handler that only records
the signal; the spin loop of :func:`pt_ros_common.node_main.run_node` sees it, leaves, and
shuts the node down in order.  A signal that arrives while the process is still starting
is seen the same way, so Ctrl-C at any moment ends with exit 0 and no traceback.

Before this module runs, the interpreter is still starting (about 0.1-0.3 s) and a SIGINT
would be Python's KeyboardInterrupt.  A launcher closes that window by starting the node
with SIGINT and SIGTERM *blocked* (the launch file's prefix
``env --block-signal=INT --block-signal=TERM``, see
``pt_bringup.launch_helpers.blocked_start_prefix``): a blocked signal stays pending across
``exec``, and :func:`install` unblocks them once its handler is in place, so the signal is
delivered to it then.

Only node processes import this module: importing it takes over the process's SIGINT.
"""

from __future__ import annotations

import os
import signal

__all__ = ["STOP", "StopFlag", "install", "ignore_from_now_on", "end_with_parent"]

#: The parent when this module was imported (the launch, for a launched node).
_PARENT = os.getppid()

_STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}


class StopFlag:
    """Which stop signal arrived first (None: none yet).

    Until :meth:`running` is called the process has no node and nothing to save: a stop
    signal then ends it at once with exit 0 (no waiting for the rest of the imports).
    """

    def __init__(self) -> None:
        self.signal: int | None = None
        self._running = False

    def running(self) -> None:
        """From now on a stop signal only sets the flag: the main loop shuts down in order."""
        self._running = True

    def __call__(self, signum: int, _frame) -> None:
        if self.signal is None:
            self.signal = signum
        if not self._running:
            os._exit(0)

    def __bool__(self) -> bool:
        return self.signal is not None


#: The process-wide flag.
STOP = StopFlag()


def install() -> StopFlag:
    """Route SIGINT and SIGTERM to :data:`STOP` (idempotent; main thread only)."""
    for sig in _STOP_SIGNALS:
        if signal.getsignal(sig) is not STOP:
            signal.signal(sig, STOP)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)   # a pending one arrives now
    return STOP


def end_with_parent() -> None:
    """Stop (SIGTERM, as :data:`STOP` sees it) when the process that started this one ends.

    For managed nodes: a launch interrupted while it is still starting its processes may
    exit without signalling the last ones, which would then run on, orphaned.  Linux only
    (``prctl(PR_SET_PDEATHSIG)``); a parent already gone by now counts as a stop signal.
    """
    import ctypes
    import ctypes.util
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != _PARENT:
        STOP(signal.SIGTERM, None)


def ignore_from_now_on() -> None:
    """Ignore further SIGINT/SIGTERM: called once the process has shut down in order.

    A launch forwards the SIGINT that Ctrl-C already sent to the whole process group, so a
    second one may arrive while the interpreter finalizes; Python puts its own handlers back
    to the default there (an exit "killed by SIGINT", code -2), but leaves an ignored signal
    ignored.
    """
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


install()

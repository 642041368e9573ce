"""Real time for a node process: scheduling, a loop clock of absolute deadlines, wall time.

Plain Python (no rclpy), so that any simulator or robot loop can use it:

:func:`set_fifo_priority`
    every thread of the process under SCHED_FIFO (the ``sched_priority`` parameter);
:class:`DeadlineClock`
    a thread of its own that sleeps to absolute deadlines ``t0 + k period`` and calls
    ``tick(k, now)`` at each, as the control loop of ros2_control's controller manager does:
    a late wake-up never shifts the later deadlines, and no callback of an executor sits
    between two ticks;
:class:`Latest`
    the hand-over of one value between threads (the newest control, from the executor's
    thread to the clock's);
:class:`WallClockSync`
    the bookkeeping of a simulator whose time keeps wall time: how many periods a late
    tick has to integrate before it publishes.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import os
import threading
import time
from typing import Any, Callable, Optional

__all__ = ["set_fifo_priority", "set_thread_fifo_priority", "DeadlineClock", "Latest",
           "WallClockSync", "SLEEPERS"]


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
    param = _fifo_param(priority)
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
                return changed, _refused(priority, exc)


def set_thread_fifo_priority(priority: int) -> str | None:
    """SCHED_FIFO at ``priority`` (1-99) for the calling thread only; the reason if refused."""
    param = _fifo_param(priority)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, param)   # 0: the calling thread (Linux)
    except OSError as exc:
        return _refused(priority, exc)
    return None


def _fifo_param(priority: int) -> os.sched_param:
    if not 1 <= int(priority) <= 99:
        raise ValueError(f"sched_priority: {priority} is not in 1..99")
    return os.sched_param(int(priority))


def _refused(priority: int, exc: OSError) -> str:
    return f"SCHED_FIFO {priority} refused: {exc.strerror} (needs CAP_SYS_NICE)"


# -- sleeping to an absolute deadline --------------------------------------------------------

class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


_CLOCK_MONOTONIC = 1   # time.monotonic()'s clock on Linux
_TIMER_ABSTIME = 1
_EINTR = 4


def _libc_clock_nanosleep():
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        fn = libc.clock_nanosleep
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.POINTER(_Timespec),
                   ctypes.POINTER(_Timespec)]
    fn.restype = ctypes.c_int
    return fn


_CLOCK_NANOSLEEP = _libc_clock_nanosleep()


def _sleep_abstime(deadline_ns: int) -> None:
    """clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) until ``deadline_ns`` (ctypes releases
    the GIL for the call); a signal's EINTR sleeps again to the same deadline.
    """
    ts = _Timespec(deadline_ns // 1_000_000_000, deadline_ns % 1_000_000_000)
    while _CLOCK_NANOSLEEP(_CLOCK_MONOTONIC, _TIMER_ABSTIME, ctypes.byref(ts), None) == _EINTR:
        pass


def _sleep_relative(deadline_ns: int) -> None:
    """time.sleep of what remains to the deadline (a relative sleep)."""
    left = deadline_ns - time.monotonic_ns()
    if left > 0:
        time.sleep(left * 1e-9)


#: How :class:`DeadlineClock` can sleep; ``"abstime"`` (the default) where libc has it.
SLEEPERS = ("abstime", "relative", "event")

#: The longest single sleep: a stop request is seen within this even at a low rate.
MAX_SLEEP_NS = 50_000_000


class DeadlineClock:
    """Call ``tick(k, now)`` from a thread of its own at the deadlines ``t0 + k period``.

    The thread sleeps to each deadline as an absolute time (``clock_nanosleep`` with
    ``TIMER_ABSTIME`` on CLOCK_MONOTONIC, the clock of :func:`time.monotonic`), so a late
    wake-up delays that tick only.  A wake-up later than whole periods skips the deadlines it
    missed (their ``k`` never comes; the callback sees the jump in ``k`` and in ``now``)
    instead of firing them back to back.

    Parameters
    ----------
    period : float
        Seconds between deadlines, > 0.
    tick : callable
        ``tick(k, now)``: k the index of the deadline (0 is the first, ``period`` after
        :meth:`start`), now the ``time.monotonic()`` of the wake-up.  It runs on the clock's
        thread: whatever it shares with other threads needs a lock or a :class:`Latest`.
        An exception it raises is counted (:attr:`errors`), handed to ``on_error`` and the
        clock goes on.
    priority : int
        0: the thread keeps the scheduling it inherits; 1-99: SCHED_FIFO at this priority
        for the clock's thread (if refused: :attr:`priority_error` says why, and it runs on).
    name : str
        The thread's name (``top -H``, ``/proc/<pid>/task/*/comm``).
    sleeper : str
        ``"abstime"`` (default), ``"relative"`` (``time.sleep`` of the time left) or
        ``"event"`` (``threading.Event.wait``): the alternatives, for the benchmark.
    on_error : callable, optional
        ``on_error(exc)``, called on the clock's thread after a tick raised.

    Attributes
    ----------
    ticks : int
        Callbacks made.
    skipped : int
        Deadlines skipped because a wake-up came whole periods late.
    errors : int
        Callbacks that raised.
    start_time : float or None
        ``time.monotonic()`` of the start: deadline k is ``start_time + (k + 1) period``.
    """

    def __init__(self, period: float, tick: Callable[[int, float], Any], *, priority: int = 0,
                 name: str = "deadline_clock", sleeper: str = "abstime",
                 on_error: Optional[Callable[[BaseException], Any]] = None) -> None:
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"period: must be a finite time > 0, got {period}")
        if sleeper not in SLEEPERS:
            raise ValueError(f"sleeper: must be one of {SLEEPERS}, got {sleeper!r}")
        if priority:
            _fifo_param(priority)
        if sleeper == "abstime" and _CLOCK_NANOSLEEP is None:
            sleeper = "relative"   # no clock_nanosleep in this libc
        self.period = float(period)
        self.period_ns = max(1, round(period * 1e9))
        self._tick = tick
        self._on_error = on_error
        self.priority = int(priority)
        self.name = name
        self.sleeper = sleeper
        self.priority_error: Optional[str] = None
        self.ticks = self.skipped = self.errors = 0
        self.start_time: Optional[float] = None
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None

    @property
    def running(self) -> bool:
        """Whether the clock's thread is alive."""
        return self._thread is not None and self._thread.is_alive()

    def start(self) -> None:
        """Start the thread; the first deadline is one period from now.  Returns once the
        thread runs at its priority (or :attr:`priority_error` says why not).

        Raises
        ------
        RuntimeError
            If it is running already.
        """
        if self.running:
            raise RuntimeError("DeadlineClock: already running")
        self._stop.clear()
        started = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(started,), name=self.name,
                                        daemon=True)
        self._thread.start()
        started.wait()

    def stop(self, timeout: float = 5.0) -> bool:
        """Stop the thread and wait for it (at most ``timeout`` s); whether it ended.

        Called from a tick (the clock's own thread), it stops the clock after that tick
        without waiting.  No tick starts after this returns True.
        """
        self._stop.set()
        th = self._thread
        if th is None or th is threading.current_thread():
            return True
        th.join(timeout)
        return not th.is_alive()

    def _sleep_until(self, deadline_ns: int) -> None:
        while not self._stop.is_set():
            now = time.monotonic_ns()
            if now >= deadline_ns:
                return
            step = min(deadline_ns, now + MAX_SLEEP_NS)
            if self.sleeper == "abstime":
                _sleep_abstime(step)
            elif self.sleeper == "relative":
                _sleep_relative(step)
            else:
                self._stop.wait((step - now) * 1e-9)

    def _run(self, started: threading.Event) -> None:
        if self.priority:
            self.priority_error = set_thread_fifo_priority(self.priority)
        t0_ns = time.monotonic_ns()
        self.start_time = t0_ns * 1e-9
        started.set()
        k = 1
        while True:
            self._sleep_until(t0_ns + k * self.period_ns)
            if self._stop.is_set():
                return
            now_ns = time.monotonic_ns()
            late = (now_ns - t0_ns) // self.period_ns   # the latest deadline passed
            if late > k:
                self.skipped += late - k
                k = late
            try:
                self._tick(k - 1, now_ns * 1e-9)
            except Exception as exc:  # noqa: BLE001 - a tick must never end the clock
                self.errors += 1
                if self._on_error is not None:
                    self._on_error(exc)
            self.ticks += 1
            k += 1


class Latest:
    """The newest value handed from one thread to another, read as one piece.

    :meth:`put` replaces the value (any object; a tuple for several fields that belong
    together), :meth:`get` returns the one put last; a reader never sees half of an update.
    Under the lock both are a few hundred nanoseconds.
    """

    def __init__(self, value: Any = None) -> None:
        self._lock = threading.Lock()
        self._value = value

    def put(self, value: Any) -> None:
        """Replace the value."""
        with self._lock:
            self._value = value

    def get(self) -> Any:
        """The value put last (or the initial one)."""
        with self._lock:
            return self._value


class WallClockSync:
    """Keep a simulation's sample clock on wall time: sample k is due at ``wall0 + k dt``.

    A simulator that publishes sample k on a tick and then integrates to k + 1 asks
    :meth:`catch_up` at each tick how many whole periods it is behind: it integrates those
    first (with the control it holds, without publishing them) so that the sample it
    publishes is the one due now.  The first tick after :meth:`reset` (or :meth:`rephase`)
    fixes ``wall0``.

    Parameters
    ----------
    dt : float
        Sample period (s), > 0.
    max_gap : float
        A tick later than this (s) is a jump of the wall clock (a suspended process, a
        debugger), not load: the clock is re-phased instead of integrating the gap.

    Attributes
    ----------
    caught_up : int
        Periods integrated without being published.
    catch_ups : int
        Ticks that had to catch up.
    early_ticks : int
        Ticks that came more than half a period early (nothing to do).
    clock_jumps : int
        Re-phasings after a gap longer than ``max_gap``.
    """

    #: :meth:`catch_up`'s answer for a tick that is to publish nothing.
    EARLY = -1

    def __init__(self, dt: float, max_gap: float = 1.0) -> None:
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt: must be a finite period > 0, got {dt}")
        self.dt = float(dt)
        self.max_gap = float(max_gap)
        self.reset()

    def reset(self) -> None:
        """A new episode: counters to 0, ``wall0`` from the next tick."""
        self.wall0: Optional[float] = None
        self.caught_up = self.catch_ups = self.early_ticks = self.clock_jumps = 0

    def rephase(self) -> None:
        """Take ``wall0`` from the next tick again (the clock resumes after a pause)."""
        self.wall0 = None

    def catch_up(self, k: int, now: float) -> int:
        """Periods to integrate before publishing sample ``k`` at monotonic time ``now``.

        Returns 0 on time, ``n > 0`` when the tick is n whole periods late (counted in
        :attr:`caught_up` as the caller integrates them; see :meth:`integrated`), or
        :data:`EARLY` when the tick is more than half a period early (a timer firing
        missed calls back to back: the sample is published already).  A gap longer than
        ``max_gap`` re-phases ``wall0`` and returns 0.
        """
        if self.wall0 is None:
            self.wall0 = now - k * self.dt
            return 0
        lag = (now - self.wall0) / self.dt - k   # periods late (jitter: |lag| < 1)
        if lag < -0.5:
            self.early_ticks += 1
            return self.EARLY
        behind = int(lag)
        if behind <= 0:
            return 0
        if behind * self.dt > self.max_gap:
            self.clock_jumps += 1
            self.wall0 = now - k * self.dt
            return 0
        self.catch_ups += 1
        return behind

    def integrated(self, periods: int = 1) -> None:
        """Count ``periods`` integrated by a catch-up."""
        self.caught_up += periods

    def values(self) -> list[tuple[str, int]]:
        """``(key, value)`` pairs for a DiagnosticStatus (``timer.caught_up_periods`` ...)."""
        return [("timer.caught_up_periods", self.caught_up), ("timer.catch_ups", self.catch_ups),
                ("timer.early_ticks", self.early_ticks)]

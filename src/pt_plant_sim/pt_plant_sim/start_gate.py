"""When the plant's episode may start, from what the graph shows (no ROS here).

An episode's first sample goes out once a controller publishes ``control``, someone
consumes ``state`` or ``output``, the node named by ``wait_for_node`` (if any) subscribes,
and every subscriber of the plant's topics is matched: a recorder started first then records
from t = 0.  A subscriber that never matches (an incompatible QoS or type) must not hold the
loop forever, so after ``match_wait_s`` of waiting for the matches alone the episode starts
anyway, and says so.
"""

from __future__ import annotations

from typing import Callable

__all__ = ["StartGate", "WAIT", "START", "START_UNMATCHED"]

#: Not yet.
WAIT = "wait"
#: Everything is there.
START = "start"
#: Everything but the matches, waited for ``match_wait_s``: start, and report it.
START_UNMATCHED = "start_unmatched"


class StartGate:
    """The wait for the loop's peers before an episode's first sample.

    Parameters
    ----------
    match_wait_s : float
        How long to wait for unmatched subscribers once everything else is there.
    """

    def __init__(self, match_wait_s: float) -> None:
        self.match_wait_s = match_wait_s
        self._since: float | None = None

    def reset(self) -> None:
        """A new episode: the match wait starts again."""
        self._since = None

    def check(self, *, controller: bool, consumers: int, awaited: Callable[[], bool],
              matched: Callable[[], bool], now: float) -> str:
        """:data:`WAIT`, :data:`START` or :data:`START_UNMATCHED`.

        Parameters
        ----------
        controller : bool
            ``control`` has a publisher.
        consumers : int
            Subscribers of ``state`` and ``output``.
        awaited, matched : callable
            Whether the ``wait_for_node`` node subscribes; whether every subscriber the graph
            shows is matched (asked only when needed: graph queries).
        now : float
            Monotonic time (s).
        """
        if not (controller and consumers):
            self._since = None   # a peer left: the match wait starts again once it is back
            return WAIT
        if not awaited():
            return WAIT
        if matched():
            return START
        if self._since is None:
            self._since = now
        if now - self._since < self.match_wait_s:
            return WAIT
        return START_UNMATCHED

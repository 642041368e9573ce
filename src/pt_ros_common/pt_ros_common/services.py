"""Calling a service soon after its server is discovered, without losing the answer.

``Client.service_is_ready()`` says that the *client* has matched the server's request
reader and response writer.  The server's response writer matches the client's response
reader on its own, in its own process, which on a loaded machine can take seconds longer;
Fast DDS's server waits 100 ms for that match when it answers, and then drops the answer: the
call is carried out and the caller never hears of it (docs/RELIABILITY.md).  A caller
therefore waits :data:`SETTLE_S` after the client first became ready, once per client, before
its first call: :func:`ready_and_settled`.
"""

from __future__ import annotations

import time
from typing import Callable

__all__ = ["SETTLE_S", "ready_and_settled"]

#: Seconds a client stays ready before its first call (discovery's other half).
SETTLE_S = 1.0


def ready_and_settled(clients, settle: float = SETTLE_S) -> Callable[[], bool]:
    """A condition for a spin loop: every client ready, and all of them for ``settle`` s.

    ``clients`` is one rclpy client or a list of them; a client that stops being ready
    restarts the wait.
    """
    clients = clients if isinstance(clients, (list, tuple)) else [clients]
    since: list = [None]

    def cond() -> bool:
        if not all(c.service_is_ready() for c in clients):
            since[0] = None
            return False
        if since[0] is None:
            since[0] = time.monotonic()
        return time.monotonic() - since[0] >= settle
    return cond

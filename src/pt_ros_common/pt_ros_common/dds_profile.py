"""Endpoints that can hold a long backlog: Fast DDS's default profiles, before ``rclpy.init``.

Fast DDS (Jazzy's default middleware) gives every reader and writer a resource limit of
5000 samples whatever the ROS history: a reader that falls more than 5000 samples behind
its writer (a recorder on a loaded machine behind a kHz lockstep loop: six topics, each its
own reader) loses every later sample, without an error, even with keep-all.  The limits
live in ``fastdds_deep_history.xml`` (200000 samples); rmw_fastrtps applies the ROS QoS of
each endpoint on top of a default profile, so reliability, history and durability stay as
the code asks.

A process that records (``record_node``) or probes a loop (the test harness) calls
:func:`use_deep_history` once before its first ``rclpy.init``.  A user's own profiles file
(``FASTRTPS_DEFAULT_PROFILES_FILE`` already set) is respected.  Other middlewares ignore it.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import MutableMapping

__all__ = ["PROFILE", "ENV", "use_deep_history"]

#: The profiles file shipped with this package.
PROFILE = Path(__file__).with_name("fastdds_deep_history.xml")
#: The variable Fast DDS 2.x (Jazzy) reads its default profiles file from.
ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"


def use_deep_history(environ: MutableMapping[str, str] = os.environ) -> bool:
    """Point Fast DDS at :data:`PROFILE` unless a profiles file is set already.

    Returns whether it did.  Must run before the process's first participant (``rclpy.init``).
    """
    if environ.get(ENV):
        return False
    environ[ENV] = str(PROFILE)
    return True

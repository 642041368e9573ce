"""Intruders: more publishers on a topic than the loop has, or a node name taken twice.

Two pt_control graphs on one domain look alike: the layout label ``t,u`` of ``control`` is
the same for every order, and the plant of one would integrate the other's controls.  A node
cannot tell two publishers' messages apart (rclpy 7.1.6 hands no publisher id to a
subscription callback, and the EventsExecutor no message info at all), so it judges by the
count of matched publishers, which DDS updates before the first message of a new publisher
can arrive:

* an **input** (the plant's ``control``, the observer's ``output`` and ``control``, the
  controller's ``state`` / ``state_estimate``) with more matched publishers than
  ``expected_publishers`` (default 1) is *intruded*: every message on it is dropped (cause
  ``foreign_publisher``) until the count is back, the node's ``/diagnostics`` status turns
  ERROR and the event ``foreign_publisher`` names every publisher the graph shows (node and
  endpoint GID).  A lockstep loop therefore stops instead of integrating a stranger's
  values; in real time the plant's control goes stale (``stale_control``);
* an **output** with publishers of other nodes (more than ``expected_publishers - 1``), and
  a second node with this node's full name, are reported the same way once a second (events
  ``foreign_publisher``, ``duplicate_node_name``).

A publisher killed with ``kill -9`` stays matched until its lease expires, so an input
stays intruded for that long after its node is restarted.
"""

from __future__ import annotations

from typing import Callable, Optional

__all__ = ["InputGuard", "GraphWatch", "describe_publishers"]


#: What rclpy names a node whose endpoint is discovered before its name.
_UNNAMED = "_NODE_NAME_UNKNOWN_"
_NONE_KNOWN = "none known yet"


def describe_publishers(node, topic: str) -> str:
    """``node (gid ...), ...`` of every publisher of ``topic`` the graph shows."""
    infos = node.get_publishers_info_by_topic(topic)
    parts = []
    for info in infos:
        ns = info.node_namespace.rstrip("/")
        gid = "".join(f"{b:02x}" for b in info.endpoint_gid)[:24]
        parts.append(f"{ns}/{info.node_name} (gid {gid})")
    return ", ".join(parts) or _NONE_KNOWN


class InputGuard:
    """Admits the messages of one input topic while it has at most ``expected`` publishers.

    Parameters
    ----------
    node : rclpy.node.Node
    health : pt_ros_common.health.Health
    topic : str
        Resolved name, for messages.
    expected : int
        Publishers the topic should have.
    """

    def __init__(self, node, health, topic: str, expected: int) -> None:
        self.node = node
        self.health = health
        self.topic = topic
        self.expected = expected
        self.subscription = None
        self.intruded = False
        self._who = ""

    def admit(self) -> bool:
        """Whether the message just received may be used (about 4 us: one matched count)."""
        n = self.subscription.get_publisher_count()
        if n <= self.expected:
            if self.intruded:
                self.intruded = False
                self.health.event("foreign_publisher_gone",
                                  f"{self.topic}: {n} publisher(s) again; inputs used again")
                self.health.clear(self.topic)
            return True
        if not self.intruded:
            self.intruded = True
            self._who = describe_publishers(self.node, self.topic)
            self.health.event("foreign_publisher", f"{self.topic}: {n} publishers, "
                              f"{self.expected} expected: {self._who}; its messages are "
                              "dropped")
            self._alarm(n)
        elif _UNNAMED in self._who or self._who == _NONE_KNOWN:
            # the endpoint is discovered before its node's name: name it once it is known
            who = describe_publishers(self.node, self.topic)
            if who != self._who:
                self._who = who
                self._alarm(n)
        self.health.drop(f"{self.topic.rsplit('/', 1)[-1]}:foreign_publisher",
                         f"{n} publishers on {self.topic}, {self.expected} expected")
        return False

    def _alarm(self, n: int) -> None:
        self.health.alarm(self.topic, f"foreign publisher on {self.topic} ({n} "
                          f"publishers: {self._who}): input dropped")


class GraphWatch:
    """Once a second: other nodes' publishers on this node's outputs, and its name taken twice.

    Parameters
    ----------
    node : rclpy.node.Node
    health : pt_ros_common.health.Health
    outputs : callable
        ``outputs() -> [resolved topic names]`` this node publishes.
    expected : callable
        ``expected() -> int``: publishers a topic of the loop should have (``expected - 1``
        other nodes may publish an output too).
    """

    def __init__(self, node, health, outputs: Callable[[], list[str]],
                 expected: Callable[[], int] = lambda: 1) -> None:
        self.node = node
        self.health = health
        self.outputs = outputs
        self.expected = expected
        self._reported: set[str] = set()

    def check(self) -> Optional[str]:
        """Report what is new; return a description of what is wrong, or None."""
        me = (self.node.get_name(), self.node.get_namespace())
        problems = []
        same = sum(1 for nm, ns in self.node.get_node_names_and_namespaces() if (nm, ns) == me)
        if same > 1:
            problems.append(("duplicate_node_name", f"{same} nodes named "
                             f"{self.node.get_fully_qualified_name()} on this domain"))
        for topic in self.outputs():
            infos = self.node.get_publishers_info_by_topic(topic)
            strangers = [i for i in infos if (i.node_name, i.node_namespace) != me]
            if len(strangers) > self.expected() - 1:
                problems.append(("foreign_publisher", f"{topic}: also published by "
                                 f"{describe_publishers(self.node, topic)}"))
        for event, text in problems:
            if text not in self._reported:
                self._reported.add(text)
                self.health.event(event, text)
        if problems:
            self.health.alarm("graph", "; ".join(text for _, text in problems))
        else:
            self.health.clear("graph")
        return "; ".join(text for _, text in problems) or None

"""The plant's own topics (``interface: state``, the default): the wire convention of the loop.

``state`` ("t,x1..xn"), ``output`` ("t,y"), in real time ``applied_control`` ("t,u"), and
``/clock`` (the sample time, for ``use_sim_time``) out; ``control`` ("t,u") and, in real
time, ``control_plan`` ("t,u1..um") in.

:class:`CanonicalInterface` and :class:`pt_plant_sim.joint_mode.JointInterface` have the
same small protocol (:class:`PlantInterface`), which :class:`pt_plant_sim.plant_node.PlantNode`
calls: begin an episode, publish a sample, say whether the episode may start, give the
control held, add to ``/diagnostics``.
"""

from __future__ import annotations

import time
from typing import Optional, Protocol

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.time import Time
from rosgraph_msgs.msg import Clock as ClockMsg

from pt_ros_common.messages import field_labels
from pt_ros_common.qos import DATA_QOS, data_qos, input_qos

from .start_gate import START, START_UNMATCHED, StartGate

__all__ = ["PlantInterface", "CanonicalInterface", "MATCH_WAIT_S"]

#: How long an episode waits for the graph's subscribers to be matched before it starts anyway
#: (a subscriber with an incompatible QoS or type is never matched).
MATCH_WAIT_S = 5.0


class PlantInterface(Protocol):
    """What the plant node asks of its topics."""

    def reset(self) -> None:
        """A new episode begins (at t = 0)."""

    def publish_sample(self, applied: Optional[float]) -> None:
        """Publish sample k (the node's ``k``, ``x``, ``t``); ``applied`` (real time): the
        control held from it on.
        """

    def ready(self) -> bool:
        """Whether the (armed) episode may start: its peers are on the graph."""

    def held_control(self, now: float) -> float:
        """Real time: the control to apply over the period that starts at this tick."""

    def caught_up_control(self, t: float) -> float:
        """Real time: the control held over the period from ``t`` that a late tick missed
        (no event).
        """

    def diagnostics(self) -> list[tuple[str, object]]:
        """Values for the plant's ``/diagnostics``."""


class CanonicalInterface:
    """``state``, ``output``, ``applied_control`` and ``/clock`` out, ``control`` and
    ``control_plan`` in.

    Parameters
    ----------
    node : pt_plant_sim.plant_node.PlantNode
        The plant node being configured (its ``params``, ``health``, ``held``, ``stale``,
        ``pub_status``; ``_on_control`` takes the controls).
    """

    def __init__(self, node) -> None:
        self.node = node
        v = node.params.values
        reliability = node.params.deployment["qos.reliability"]
        qos = data_qos(reliability)
        self.pub_state = node.managed_publisher("state", field_labels("x", v["order"]), qos)
        self.pub_output = node.managed_publisher("output", ["t", "y"], qos)
        self.pub_applied = (None if v["lockstep"] else
                            node.managed_publisher("applied_control", ["t", "u"], qos))
        self.pub_clock = (node.managed("lifecycle_publisher", node.create_lifecycle_publisher(
            ClockMsg, "/clock", DATA_QOS)) if v["publish_clock"] else None)
        node.managed_input("control", node._on_control, input_qos(reliability, v["lockstep"]))
        if not v["lockstep"]:
            node.managed_input("control_plan", node._on_plan, input_qos(reliability, False))
        self.gate = StartGate(MATCH_WAIT_S)
        self.output_first = False   # output feedback only: an observer waits for y

    def reset(self) -> None:
        """A new episode: wait for the peers again."""
        self.gate.reset()

    def publish_sample(self, applied: Optional[float] = None) -> None:
        # the topic the loop waits for goes first (state, or output when only an observer
        # listens, see ready), after applied_control only, which its reader takes before
        # the sample it is of: the others are then off the loop's critical path
        node = self.node
        t = node.t
        y = node.plant.output(node.x, node.k, t)
        x = node.x.tolist()
        if applied is not None and self.pub_applied.has_subscribers():
            self.pub_applied.publish(t, [applied])
        if self.output_first:
            self.pub_output.publish(t, [y])
            self.pub_state.publish(t, x)
        else:
            self.pub_state.publish(t, x)
            self.pub_output.publish(t, [y])
        if self.pub_clock is not None and self.pub_clock.get_subscription_count():
            self.pub_clock.publish(ClockMsg(clock=Time(nanoseconds=round(t * 1e9)).to_msg()))

    def ready(self) -> bool:
        """A controller and a consumer on the graph, the ``wait_for_node`` node subscribed, and
        every subscriber matched (or :data:`MATCH_WAIT_S` waited for that).
        """
        node = self.node
        n_state = node.count_subscribers(self._resolved("state"))
        self.output_first = n_state == 0
        verdict = self.gate.check(
            controller=node.count_publishers(self._resolved("control")) > 0,
            consumers=n_state + node.count_subscribers(self._resolved("output")),
            awaited=self._awaited_node_subscribed, matched=self._all_matched,
            now=time.monotonic())
        if verdict == START_UNMATCHED:
            node.health.event("unmatched_subscribers", f"a subscriber of the plant's topics "
                              f"was not matched within {MATCH_WAIT_S} s (QoS or type?); "
                              "starting")
        return verdict in (START, START_UNMATCHED)

    def held_control(self, now: float) -> float:
        """The newest control (a plan's entry for this sample), or ``stale_control`` once it
        is older than ``control_timeout``.
        """
        node = self.node
        v = node.params.values
        timeout = v["control_timeout"]
        held = node.held.get()
        u, received = held.at(node.t, node.dt), held.received
        if timeout > 0.0 and now - max(received, node._timeout_from) > timeout:
            if not node.stale:
                node.stale = True
                node.health.set_state(DiagnosticStatus.WARN, f"control older than {timeout} s:"
                                                             f" applying {v['stale_control']}")
            node.health.event("stale_control", f"no control for > {timeout} s "
                                               f"({v['stale_control']})")
            return u if v["stale_control"] == "hold" else 0.0
        if node.stale:
            node.stale = False
            node.health.set_state(DiagnosticStatus.OK, "running")
            node.health.event("control_fresh", "control fresh again")
        return u

    def caught_up_control(self, t: float) -> float:
        """The control held over the missed period from ``t``: a plan's entry for it, else
        the newest control (what the next report says the caught-up periods held:
        :class:`pt_core.predict.AppliedControls`), the last one applied once stale.
        """
        node = self.node
        return node.u if node.stale else node.held.get().at(t, node.dt)

    def diagnostics(self) -> list[tuple[str, object]]:
        return []

    # -- the graph ---------------------------------------------------------------------------
    def _resolved(self, topic: str) -> str:
        return self.node.resolve_topic_name(topic)

    def _all_matched(self) -> bool:
        """Every subscriber of the plant's topics that the graph shows is matched."""
        node = self.node
        pubs = [(self.pub_state.publisher, "state"), (self.pub_output.publisher, "output"),
                (node.pub_status.publisher, "~/status")]
        if self.pub_clock is not None:
            pubs.append((self.pub_clock, "/clock"))
        if self.pub_applied is not None:
            pubs.append((self.pub_applied.publisher, "applied_control"))
        return all(p.get_subscription_count() >= node.count_subscribers(self._resolved(name))
                   for p, name in pubs)

    def _awaited_node_subscribed(self) -> bool:
        """``wait_for_node``: that node is on the graph as a subscriber of ``state`` or
        ``output`` (its endpoints are then counted by :meth:`_all_matched`, which waits for
        every counted one to be matched).
        """
        wanted = self.node.params.values["wait_for_node"]
        if not wanted:
            return True
        for topic in ("state", "output"):
            for info in self.node.get_subscriptions_info_by_topic(self._resolved(topic)):
                ns = info.node_namespace.rstrip("/")
                if f"{ns}/{info.node_name}" == wanted:
                    return True
        return False

"""Managed (lifecycle) pt_control nodes: what each transition does, in one place.

Every node of the loop is an ``rclpy.lifecycle.LifecycleNode``:

``configure``
    read and check the parameters (:meth:`NodeParameters.configure`); a rejected value
    fails the transition with its rule in the log and on ``/diagnostics``, and the node
    stays *unconfigured* and alive (fix it with ``ros2 param set``, configure again); then
    create the publishers, subscriptions and services (:meth:`ManagedNode.setup`);
``activate``
    start working (:meth:`ManagedNode.start`: the plant's episode begins, the controller
    answers its inputs); a node's working timers are made here with
    :meth:`ManagedNode.active_timer` (on the executor) or :meth:`ManagedNode.active_clock`
    (a thread of its own sleeping to absolute deadlines);
``deactivate``
    stop working: the working timers and clocks are stopped, then :meth:`ManagedNode.stop` (the
    controller publishes u = 0 once, the plant stops advancing);
``cleanup`` / ``shutdown``
    stop, destroy what ``configure`` created (:meth:`ManagedNode.teardown`).

The parameter services and ``/diagnostics`` (1 Hz, the lifecycle state included) exist in
every state.  A node started without a lifecycle manager (``ros2 run``) configures and
activates itself unless its ``managed`` parameter is true
(:func:`pt_ros_common.node_main.run_node`).
"""

from __future__ import annotations

import functools
import time
import traceback
from typing import Any, Callable, Mapping

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from lifecycle_msgs.srv import ChangeState
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from std_msgs.msg import Float64MultiArray

from .graph import GraphWatch, InputGuard
from .health import Health
from .messages import ArrayPublisher
from .parameters import NODE_OPTIONS, BadParameterFile, NodeParameters
from .realtime import DeadlineClock

__all__ = ["ManagedNode", "WALL", "transition", "refuse_bad_transitions"]

SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE

#: The clock of every pt_control timer: wall (steady) time, whatever ``use_sim_time`` says.
WALL = Clock(clock_type=ClockType.STEADY_TIME)

#: Seconds a node waits at shutdown for its readers to acknowledge what it published.
FLUSH_S = 1.0


def transition(callback):
    """Decorate a transition callback (``on_configure`` ...): an exception it raises is logged
    with its traceback and the transition ends in ERROR.  rclpy turns such an exception into
    ERROR without a word, so a transition could fail with no reason anywhere.
    """
    @functools.wraps(callback)
    def logged(node, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            return callback(node, state)
        except Exception:  # noqa: BLE001 - reported, then rclpy's ERROR path
            node.get_logger().error(f"{callback.__name__} raised (the transition fails):\n"
                                    f"{traceback.format_exc()}")
            return TransitionCallbackReturn.ERROR
    return logged


def refuse_bad_transitions(node) -> None:
    """Answer a transition the current state does not have with ``success: false`` and a
    warning naming it, instead of rclpy's exception in the service callback (which logs
    FATAL and leaves the caller without an answer).
    """
    for srv in node.services:
        if srv.srv_type is ChangeState:
            inner = srv.callback

            def safe(request, response, inner=inner):
                try:
                    return inner(request, response)
                except Exception as exc:  # noqa: BLE001 - rclpy raises RCLError here
                    t = request.transition
                    node.get_logger().warning(
                        f"refused lifecycle transition {t.label or t.id} in state "
                        f"{getattr(node, 'state_label', '?')}: {exc}")
                    response.success = False
                    return response
            srv.callback = safe


class ManagedNode(LifecycleNode):
    """A pt_control node with the lifecycle above; subclasses fill in the four hooks.

    Parameters
    ----------
    name : str
        Node name (``plant``, ``observer``, ``controller``).
    role : str
        The node's role in the loop: whose parameters to declare (:func:`pt_core.nodes.node_specs`).
    builder : callable
        pt_core's builder of the node's object from its parameters.

    Attributes
    ----------
    params : NodeParameters
    health : Health
        Counters and ``/diagnostics``.
    active : bool
        Whether the node is in the *active* state.
    """

    def __init__(self, name: str, role: str, builder: Callable[[Mapping[str, Any]], Any]) -> None:
        super().__init__(name, **NODE_OPTIONS)
        self.active = False
        self.state_label = "unconfigured"
        self.configure_error = ""
        self._entities: list[tuple[str, Any]] = []
        self._active_timers: list[Any] = []
        self._active_clocks: list[DeadlineClock] = []
        self.params = NodeParameters(self, role, builder, self._params_changed)
        self.health = Health(self, self._health_values)
        self.health.set_state(DiagnosticStatus.OK, "unconfigured")
        self.input_guards: list[InputGuard] = []
        self._outputs: list[str] = []
        self.graph = GraphWatch(self, self.health, lambda: self._outputs,
                                lambda: self.params.deployment["expected_publishers"])
        self.create_timer(1.0, self._report, clock=WALL)
        refuse_bad_transitions(self)

    # -- hooks of the subclasses ------------------------------------------------------------
    def setup(self, built: Any) -> None:
        """Create the node's interfaces from its configured object (``configure``)."""

    def start(self) -> None:
        """Begin working (``activate``)."""

    def stop(self) -> None:
        """Stop working (``deactivate``, and before ``shutdown`` of an active node); the
        working timers are gone already.
        """

    def on_params(self, values: dict, built: Any) -> None:
        """Use accepted parameter changes (configured nodes only)."""

    def diagnostics(self) -> list[tuple[str, Any]]:
        """``(key, value)`` pairs for ``/diagnostics``."""
        return []

    # -- interfaces that configure creates and cleanup destroys ----------------------------
    def managed_publisher(self, topic: str, labels, qos, watch: bool = True) -> ArrayPublisher:
        """An :class:`ArrayPublisher` on a lifecycle publisher (publishes only when active);
        ``watch``: nobody else may publish this topic (:class:`GraphWatch`).
        """
        pub = ArrayPublisher(self, topic, labels, qos, lifecycle=True)
        self._entities.append(("lifecycle_publisher", pub.publisher))
        if watch:
            self._outputs.append(pub.publisher.topic_name)
        return pub

    def managed_lifecycle_publisher(self, msg_type, topic: str, qos, watch: bool = True):
        """A lifecycle publisher of any message type (not of the wire convention: e.g. a
        ros2_control command or ``sensor_msgs/JointState``); ``watch`` as for
        :meth:`managed_publisher`.
        """
        pub = self.create_lifecycle_publisher(msg_type, topic, qos)
        self._entities.append(("lifecycle_publisher", pub))
        if watch:
            self._outputs.append(pub.topic_name)
        return pub

    def managed_input(self, topic: str, callback, qos,
                      msg_type=Float64MultiArray) -> InputGuard:
        """A subscription of an input topic whose callback runs only while the node is active
        and the topic has no more publishers than ``expected_publishers`` (``msg_type``:
        the wire convention's array unless given).
        """
        guard = InputGuard(self, self.health, self.resolve_topic_name(topic),
                           self.params.deployment["expected_publishers"])

        def on_message(msg) -> None:
            if self.active and guard.admit():
                callback(msg)

        guard.subscription = self.managed("subscription", self.create_subscription(
            msg_type, topic, on_message, qos))
        self.input_guards.append(guard)
        return guard

    def active_timer(self, period: float, callback: Callable[[], None]) -> Any:
        """A wall-clock timer that runs while the node is active (create it in
        :meth:`start`): deactivate, shutdown and error destroy it before :meth:`stop`, so
        no tick comes after the node stopped, and a reactivated node has one timer again.
        """
        timer = self.create_timer(period, callback, clock=WALL)
        self._active_timers.append(timer)
        return timer

    def active_clock(self, period: float, tick: Callable[[int, float], None]) -> DeadlineClock:
        """A :class:`~pt_ros_common.realtime.DeadlineClock` calling ``tick(k, now)`` on a
        thread of its own while the node is active (create it in :meth:`start`), at the
        node's ``sched_priority``; stopped, like the working timers, before :meth:`stop`.
        ``tick`` runs beside the executor's callbacks: what they share needs a lock.
        """
        clock = DeadlineClock(period, tick, priority=self.params.deployment["sched_priority"],
                              name=f"{self.get_name()}_clock", on_error=self._clock_error)
        clock.start()
        if clock.priority_error:
            self.get_logger().warning(f"{clock.name}: {clock.priority_error}; its thread runs "
                                      "with the default scheduling")
        self._active_clocks.append(clock)
        return clock

    def _clock_error(self, exc: BaseException) -> None:
        self.health.event("clock_tick_error", repr(exc))

    def _stop_working(self) -> None:
        """Stop the working timers and clocks, then the subclass's :meth:`stop` (active
        nodes).
        """
        for timer in self._active_timers:
            self.destroy_timer(timer)
        self._active_timers.clear()
        for clock in self._active_clocks:
            if not clock.stop():
                self.get_logger().error(f"{clock.name}: a tick did not end within 5 s")
        self._active_clocks.clear()
        if self.active:
            self.stop()              # may still publish (the controller's u = 0)
            self.active = False

    def _flush_publishers(self, budget_s: float = FLUSH_S) -> None:
        """Before the publishers go: let their matched readers acknowledge what is sent,
        for at most ``budget_s`` in all.  A recorder behind the loop gets the tail of the
        episode that would otherwise leave with this process (Ctrl-C right after the
        episode's end: the last 216 of 8001 samples were missing from a loaded launch's bag).
        """
        end = time.monotonic() + budget_s
        for entity_type, entity in self._entities:
            left = end - time.monotonic()
            if entity_type != "lifecycle_publisher" or left <= 0:
                continue
            try:
                entity.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
            except Exception:  # noqa: BLE001 - best effort on the way out
                pass

    def managed(self, entity_type: str, entity: Any) -> Any:
        """Register a subscription, service, timer or publisher for :meth:`teardown`."""
        self._entities.append((entity_type, entity))
        return entity

    def teardown(self) -> None:
        """Destroy what :meth:`setup` created."""
        for entity_type, entity in reversed(self._entities):
            getattr(self, f"destroy_{entity_type}")(entity)
        self._entities.clear()
        self.input_guards.clear()
        self._outputs.clear()

    # -- transitions ------------------------------------------------------------------------
    @transition
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            built = self.params.configure()
        except BadParameterFile as exc:
            self.configure_error = str(exc)
            self.get_logger().error(f"configure failed: {exc}")
            self.health.set_state(DiagnosticStatus.ERROR, f"unconfigured: {exc}")
            return FAILURE
        self.setup(built)
        self._enter("inactive")
        return SUCCESS

    @transition
    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        super().on_activate(state)   # enables the lifecycle publishers first
        self.active = True
        self.start()
        self._enter("active", "running")
        return SUCCESS

    @transition
    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_working()
        super().on_deactivate(state)
        self._enter("inactive")
        return SUCCESS

    @transition
    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.teardown()
        self.params.unconfigure()
        self._enter("unconfigured")
        return SUCCESS

    @transition
    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_working()
        self._flush_publishers()
        self.teardown()
        self._enter("finalized")
        return SUCCESS

    @transition
    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.get_logger().error(f"error in a transition from {state.label}: cleaning up")
        self._stop_working()
        self.teardown()
        self.params.unconfigure()
        self._enter("unconfigured")
        return SUCCESS

    # -- plumbing ---------------------------------------------------------------------------
    def _params_changed(self, values: dict, built: Any) -> None:
        self.on_params(values, built)

    def _report(self) -> None:
        """1 Hz: look at the graph (configured nodes), then publish ``/diagnostics``."""
        if self.params.configured:
            self.graph.check()
        self.health.publish()

    def _enter(self, label: str, message: str = "") -> None:
        self.state_label = label
        self.health.set_state(DiagnosticStatus.OK, message or label)

    def _health_values(self) -> list[tuple[str, Any]]:
        return [("lifecycle", self.state_label)] + (self.diagnostics()
                                                   if self.params.configured else [])

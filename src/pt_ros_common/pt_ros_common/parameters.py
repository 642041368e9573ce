"""Declare a node's parameters from pt_core's specs and validate every change.

:class:`NodeParameters` declares each :class:`pt_core.params.ParamSpec` with a
``ParameterDescriptor`` (description, range, read-only), reads the resolved
values, and registers an on-set callback that merges a proposed change into
the current values and runs the node's pt_core builder on the result: a
``ValueError`` from pt_core becomes the rejection reason, so ``ros2 param
set`` reports exactly the rule that failed and the old value stays.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.node import Node
from rclpy.parameter import Parameter

from pt_core.params import NODE_SPECS, ParamSpec, is_ros_own, resolve_params

__all__ = ["NodeParameters", "descriptor_of", "BadParameterFile"]

_TYPES = {
    "int": ParameterType.PARAMETER_INTEGER,
    "double": ParameterType.PARAMETER_DOUBLE,
    "bool": ParameterType.PARAMETER_BOOL,
    "string": ParameterType.PARAMETER_STRING,
    "double_array": ParameterType.PARAMETER_DOUBLE_ARRAY,
}


class BadParameterFile(RuntimeError):
    """The node's start-up parameters break a rule; the message says which."""


def descriptor_of(spec: ParamSpec) -> ParameterDescriptor:
    """The ``ParameterDescriptor`` of a spec (what ``ros2 param describe`` shows)."""
    d = ParameterDescriptor(name=spec.name, type=_TYPES[spec.kind], read_only=spec.read_only)
    text = spec.description
    if spec.choices:
        text += f" One of: {', '.join(spec.choices)}."
    d.description = text
    if spec.kind == "double" and spec.lo is not None and spec.hi is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.lo),
                                                     to_value=float(spec.hi), step=0.0)]
    if spec.kind == "int" and spec.lo is not None and spec.hi is not None:
        d.integer_range = [IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi), step=1)]
    return d


def _ros_value(v: Any) -> Any:
    return list(v) if isinstance(v, (list, tuple)) else v


class NodeParameters:
    """The parameters of one pt_control node.

    Parameters
    ----------
    node : rclpy.node.Node
        The node.
    kind : {"plant", "observer", "controller"}
        Which spec list of :data:`pt_core.params.NODE_SPECS` to declare.
    builder : callable
        ``builder(values) -> object``; raises ValueError on a bad combination.
    on_change : callable
        ``on_change(values, built)`` after an accepted change.

    Raises
    ------
    BadParameterFile
        When the start-up values (parameter file, ``-p`` overrides) are invalid.
    """

    def __init__(self, node: Node, kind: str, builder: Callable[[Mapping[str, Any]], Any],
                 on_change: Callable[[dict, Any], None]) -> None:
        self._node = node
        self._kind = kind
        self._builder = builder
        self._on_change = on_change
        self._ready = False
        specs = NODE_SPECS[kind]
        node.add_on_set_parameters_callback(self._on_set)
        try:
            order_spec = specs[0]
            assert order_spec.name == "order"
            n = node.declare_parameter("order", order_spec.default, descriptor_of(order_spec)).value
            for spec in specs[1:]:
                node.declare_parameter(spec.name, _ros_value(spec.default_for(n)),
                                       descriptor_of(spec))
        except Exception as exc:  # rclpy raises several exception types here
            raise BadParameterFile(f"{node.get_name()}: invalid parameter: {exc}") from None
        names = {s.name for s in specs}
        unknown = sorted(p for p in node._parameter_overrides
                         if p not in names and not is_ros_own(p))
        if unknown:
            raise BadParameterFile(f"{node.get_name()}: unknown parameter(s) {unknown} "
                                   f"(see README, 'Parameters')")
        self.values = self._read()
        try:
            self.built = builder(self.values)
        except ValueError as exc:
            raise BadParameterFile(f"{node.get_name()}: {exc}") from None
        self._ready = True

    def _read(self) -> dict[str, Any]:
        raw = {s.name: self._node.get_parameter(s.name).value for s in NODE_SPECS[self._kind]}
        for s in NODE_SPECS[self._kind]:
            if s.kind == "double_array":
                raw[s.name] = [float(v) for v in raw[s.name]]
        return resolve_params(self._kind, raw)

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        if not self._ready:
            return SetParametersResult(successful=True)
        proposed = dict(self.values)
        for p in params:
            if p.name not in proposed:
                continue  # use_sim_time and other rclpy parameters
            v = p.value
            if p.type_ == Parameter.Type.DOUBLE_ARRAY:
                v = [float(e) for e in v]
            proposed[p.name] = v
        try:
            proposed = resolve_params(self._kind, proposed)
            built = self._builder(proposed)
        except ValueError as exc:
            self._node.get_logger().warn(f"rejected parameter change: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        self.values = proposed
        self.built = built
        self._on_change(proposed, built)
        changed = ", ".join(f"{p.name}={p.value}" for p in params)
        self._node.get_logger().info(f"parameters changed: {changed}")
        return SetParametersResult(successful=True)

"""Declare a node's parameters from their specs and validate every change, the rclpy way.

:class:`NodeParameters` declares each :class:`pt_core.params.ParamSpec` of a node (pt_core's,
for the controller only the selected law's, and the deployment ones of
:mod:`pt_ros_common.deployment`) with a ``ParameterDescriptor`` derived from the spec
(description, range, rule, read-only).  Then

* **declaration never fails**: a start-up value (parameter file, ``-p``) that breaks its
  rule, or an unknown name, is recorded, and the parameter keeps its default; the node
  stays alive and :meth:`NodeParameters.configure` (the lifecycle ``configure``
  transition) fails with every reason;
* **on-set validates only** (``add_on_set_parameters_callback``): the proposed values must
  pass their spec, and once configured the node's pt_core builder must accept the whole
  new set; a ``ValueError`` becomes the rejection reason, so ``ros2 param set`` prints the
  rule that failed and the old value stays;
* **post-set applies** (``add_post_set_parameters_callback``): the accepted values are
  rebuilt into the node's pt_core object and handed to ``on_change``.

A node outside the loop (the recorder, the lifecycle manager) passes its own ``specs``
instead: exactly those parameters are declared, with the same descriptors, rules and
refusals, and its values are the specs' checked values (no order, no pt_core builder).

Nothing here reads private rclpy attributes: the start-up overrides are found by creating
the node with ``automatically_declare_parameters_from_overrides=True``
(:data:`NODE_OPTIONS`) and re-declaring each one with its descriptor.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping, Optional, Sequence

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.node import Node
from rclpy.parameter import Parameter

from pt_core.nodes import law_parameter, node_specs, resolve_params
from pt_core.params import ORDER, ParamSpec

from .deployment import SPECS as DEPLOYMENT_SPECS
from .deployment import is_ros_own

__all__ = ["NodeParameters", "descriptor_of", "BadParameterFile", "NODE_OPTIONS"]

#: Keyword arguments every pt_control node passes to ``Node.__init__``.
NODE_OPTIONS = {"automatically_declare_parameters_from_overrides": True}

_TYPES = {
    "int": ParameterType.PARAMETER_INTEGER,
    "double": ParameterType.PARAMETER_DOUBLE,
    "bool": ParameterType.PARAMETER_BOOL,
    "string": ParameterType.PARAMETER_STRING,
    "double_array": ParameterType.PARAMETER_DOUBLE_ARRAY,
    "string_array": ParameterType.PARAMETER_STRING_ARRAY,
}


_ARRAY_TYPES = {"double_array": Parameter.Type.DOUBLE_ARRAY,
                "string_array": Parameter.Type.STRING_ARRAY}


class BadParameterFile(RuntimeError):
    """The node's start-up parameters break a rule; the message says which."""


def descriptor_of(spec: ParamSpec) -> ParameterDescriptor:
    """The ``ParameterDescriptor`` of a spec (what ``ros2 param describe`` shows).

    A closed range becomes ``floating_point_range`` / ``integer_range`` (which rclpy then
    enforces too); every bound, open or closed, and the length rule of an array are in
    ``additional_constraints`` as the sentence the rejection would give.
    """
    d = ParameterDescriptor(name=spec.name, type=_TYPES[spec.value_type], read_only=spec.read_only)
    text = spec.description
    if spec.choices:
        text += f" One of: {', '.join(spec.choices)}."
    d.description = text
    rules = []
    if spec.lo is not None or spec.hi is not None:
        rules.append(spec.rule_text())
    if spec.length is not None:
        rules.append(f"length {spec.length_text or spec.length}")
    d.additional_constraints = "; ".join(rules)
    closed = spec.lo is not None and spec.hi is not None and not (spec.lo_open or spec.hi_open)
    if closed and spec.value_type == "double":
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.lo),
                                                     to_value=float(spec.hi), step=0.0)]
    if closed and spec.value_type == "int":
        d.integer_range = [IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi), step=1)]
    return d


def _as_value(spec: ParamSpec, value: Any) -> Any:
    if spec.value_type == "string_array":
        return [str(v) for v in value]
    return [float(v) for v in value] if spec.value_type == "double_array" else value


class NodeParameters:
    """The parameters of one pt_control node.

    Parameters
    ----------
    node : rclpy.node.Node
        The node, created with :data:`NODE_OPTIONS`.
    role : str
        The node's role in the loop (``"plant"``, ``"observer"``, ``"controller"`` ...): whose
        specs to declare (:func:`pt_core.nodes.node_specs`); with ``specs``, the name that
        refusals are given under.
    builder : callable
        ``builder(values) -> object``; raises ValueError on a bad combination (default with
        ``specs``: the values themselves).
    on_change : callable
        ``on_change(values, built)`` after an accepted change, once configured.
    specs : sequence of ParamSpec, optional
        The parameters of a node outside the loop: only these are declared (none of
        pt_core's, none of the deployment ones but those it lists), and its values are
        checked one by one.

    Attributes
    ----------
    errors : dict
        ``{name: reason}`` of the start-up values that were refused.
    values, built
        The resolved pt_core parameters and the built object (after :meth:`configure`).
    deployment : dict
        The values of :mod:`pt_ros_common.deployment`'s parameters.
    """

    def __init__(self, node: Node, role: str,
                 builder: Optional[Callable[[Mapping[str, Any]], Any]] = None,
                 on_change: Optional[Callable[[dict, Any], None]] = None,
                 specs: Optional[Sequence[ParamSpec]] = None) -> None:
        self._node = node
        self._role = role
        self._builder = builder or dict
        self._on_change = on_change or (lambda values, built: None)
        self._own = tuple(specs) if specs is not None else None
        self._declaring = True
        self.configured = False
        self.errors: dict[str, str] = {}
        self.values: dict[str, Any] = {}
        self.built: Any = None
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)
        overrides = {name: node.get_parameter(name).value
                     for name in node.list_parameters([], 0).names if not is_ros_own(name)}
        for name in overrides:
            node.undeclare_parameter(name)
        n = law = None
        if self._own is None:
            n = self._declare(ORDER, overrides)
            law = self._declare(law_parameter(), overrides, n) if role == "controller" else None
            self.specs: tuple[ParamSpec, ...] = node_specs(role, law) + DEPLOYMENT_SPECS
        else:
            self.specs = self._own
        for spec in self.specs:
            if not node.has_parameter(spec.name):
                self._declare(spec, overrides, n)
        unknown = sorted(set(overrides) - {s.name for s in self.specs})
        if unknown:
            self.errors["(unknown)"] = (f"unknown parameter(s) {unknown} for {role}"
                                        + (f" with law {law!r}" if law else "")
                                        + " (see README, 'Parameters')")
        self.deployment = {s.name: node.get_parameter(s.name).value for s in DEPLOYMENT_SPECS
                           if s in self.specs}
        self._declaring = False

    def _declare(self, spec: ParamSpec, overrides: Mapping[str, Any],
                 n: Optional[int] = None) -> Any:
        """Declare ``spec`` with its override if that passes the rule, else its default."""
        order = n if n is not None else ORDER.default
        value = spec.default_for(order)
        if spec.name in overrides:
            try:
                value = spec.check(overrides[spec.name], n, strict=True)
            except ValueError as exc:
                self.errors[spec.name] = f"{self._role}.{exc}"
        value = _as_value(spec, value)
        desc = descriptor_of(spec)
        if spec.value_type in _ARRAY_TYPES and not value:
            # rclpy types an empty list as a byte array: declare by type, then set [] (with
            # a writable copy of the descriptor: rclpy keeps the object it is given)
            writable = descriptor_of(spec)
            writable.read_only = False
            array_type = _ARRAY_TYPES[spec.value_type]
            self._node.declare_parameter(spec.name, array_type, writable, ignore_override=True)
            self._node.set_parameters([Parameter(spec.name, array_type, [])])
            if desc.read_only:
                self._node.set_descriptor(spec.name, desc)
        else:
            self._node.declare_parameter(spec.name, value, desc, ignore_override=True)
        return value

    # -- configure ------------------------------------------------------------------------
    def configure(self) -> Any:
        """Check the declared values together and build the node's object.

        Raises
        ------
        BadParameterFile
            With every refused start-up value, or the builder's reason.
        """
        if self.errors:
            raise BadParameterFile(f"{self._node.get_name()}: invalid parameter(s): "
                                   + "; ".join(self.errors.values()))
        try:
            values = self._resolve(self._current())
            built = self._builder(values)
        except ValueError as exc:
            raise BadParameterFile(f"{self._node.get_name()}: {exc}") from None
        self.values, self.built = values, built
        self.configured = True
        return built

    def unconfigure(self) -> None:
        """Forget the built object (lifecycle ``cleanup``): changes are checked one by one."""
        self.configured = False
        self.built = None

    def _current(self) -> dict[str, Any]:
        return {s.name: self._node.get_parameter(s.name).value for s in self.specs}

    def _resolve(self, raw: Mapping[str, Any]) -> dict[str, Any]:
        spec = {s.name: s for s in self.specs}
        if self._own is not None:
            return {k: spec[k].check(_as_value(spec[k], v), strict=True,
                                     where=f"{self._role}.{k}") for k, v in raw.items()}
        model = {k: _as_value(spec[k], v) for k, v in raw.items()
                 if k in spec and spec[k] not in DEPLOYMENT_SPECS}
        return resolve_params(self._role, model)

    # -- changes --------------------------------------------------------------------------
    def _proposed(self, params: Sequence[Parameter]) -> dict[str, Any]:
        current = self._current()
        for p in params:
            if p.name in current:
                current[p.name] = p.value
        return current

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        """Validate a proposed change; never apply it here."""
        if self._declaring:
            return SetParametersResult(successful=True)
        specs = {s.name: s for s in self.specs}
        try:
            n = self._node.get_parameter("order").value if self._own is None else None
            for p in params:
                if p.name in specs:
                    specs[p.name].check(_as_value(specs[p.name], p.value)
                                        if p.type_ == Parameter.Type.DOUBLE_ARRAY else p.value,
                                        n, strict=True, where=f"{self._role}.{p.name}")
            if self.configured:
                self._builder(self._resolve(self._proposed(params)))
        except ValueError as exc:
            self._node.get_logger().warning(f"rejected parameter change: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _post_set(self, params: list[Parameter]) -> None:
        """Apply an accepted change (also called for declarations: ignored then)."""
        if self._declaring:
            return
        for p in params:
            self.errors.pop(p.name, None)   # a refused start-up value, now set right
            if p.name in self.deployment:
                self.deployment[p.name] = p.value
        if not self.configured:
            return
        values = self._resolve(self._current())
        self.values, self.built = values, self._builder(values)
        self._on_change(values, self.built)
        changed = ", ".join(f"{p.name}={p.value}" for p in params)
        self._node.get_logger().info(f"parameters changed: {changed}")

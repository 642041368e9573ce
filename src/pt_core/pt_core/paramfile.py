"""Reading ROS 2 parameter files into plain parameter dicts (the file format reader).

One YAML file configures the nodes of an example and ``pt-sim`` alike.  Its format is the
standard one of ROS 2 parameter files: a map of node names, each holding a
``ros__parameters`` map; ``/**`` holds what every node shares; a key may carry a
namespace or wildcards (``/**/plant`` applies to a plant in any namespace; only the last
path component names the node here)::

    /**:
      ros__parameters:
        order: 3
        rate_hz: 1000.0
    /**/controller:
      ros__parameters:
        law: ntv
        ntv.k: 6.0

:func:`load_params_file` returns ``{node: {name: value}}`` for the plant, observer and
controller, the ``/**`` values merged under each node's own.

**Parameter layers.**  A file also holds settings pt_core does not know: how a node is
deployed (middleware settings, scheduling) and the parameters the ROS client library itself
declares.  The package
that owns them registers a :class:`ParameterLayer` under the entry-point group
``pt_core.parameter_layers`` (pt_ros_common does); :func:`split_layers` checks such names
with their layer's rules and keeps them out of the model dicts, so that a typo is still an
error and pt_core still knows nothing of ROS.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any, Callable, Mapping

import yaml

from .params import ParamSpec

__all__ = ["ParameterLayer", "parameter_layers", "split_layers", "flatten", "parse_params",
           "load_params_file", "NODE_NAMES"]

#: The sections of a parameter file that pt_core reads (the loop's nodes, and the
#: ros2_control bridge of pt_core.joint and the MuJoCo robot of pt_core.robot, which pt-sim
#: does not run).
NODE_NAMES = ("plant", "observer", "controller", "ros2_control_bridge", "mujoco_sim")
#: Entry-point group of the parameter layers.
LAYER_GROUP = "pt_core.parameter_layers"


@dataclass(frozen=True)
class ParameterLayer:
    """Parameters of a node that belong to another package than pt_core.

    Attributes
    ----------
    name : str
        Who owns them (for messages and docs/parameters.md).
    specs : tuple of ParamSpec
        Parameters with a rule, checked like pt_core's.
    nodes : tuple of str
        The nodes that have them.
    foreign : callable
        ``foreign(name) -> bool`` for names accepted with any value (the client library's own).
    """

    name: str
    specs: tuple[ParamSpec, ...]
    nodes: tuple[str, ...] = NODE_NAMES
    foreign: Callable[[str], bool] = field(default=lambda name: False)

    def owns(self, node: str, name: str) -> bool:
        """Whether ``name`` of ``node`` belongs to this layer."""
        return self.foreign(name) or (node in self.nodes and
                                      any(s.name == name for s in self.specs))


@functools.lru_cache(maxsize=1)
def parameter_layers() -> tuple[ParameterLayer, ...]:
    """Every layer registered under ``pt_core.parameter_layers`` (loaded once)."""
    layers = []
    for ep in metadata.entry_points(group=LAYER_GROUP):
        layer = ep.load()
        if not isinstance(layer, ParameterLayer):
            raise TypeError(f"entry point {ep.name} ({ep.value}) is not a ParameterLayer")
        layers.append(layer)
    return tuple(sorted(layers, key=lambda layer: layer.name))


def split_layers(node: str, values: Mapping[str, Any],
                 strict: bool = True) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(pt_core's values, the layers' values)`` of one node, the latter checked.

    Raises
    ------
    ValueError
        When a layer's value breaks its rule.
    """
    own: dict[str, Any] = {}
    other: dict[str, Any] = {}
    layers = parameter_layers()
    for name, value in values.items():
        layer = next((lay for lay in layers if lay.owns(node, name)), None)
        if layer is None:
            own[name] = value
            continue
        spec = next((s for s in layer.specs if s.name == name), None)
        other[name] = value if spec is None else spec.check(value, strict=strict,
                                                            where=f"{node}.{name}")
    return own, other


def flatten(d: Mapping, prefix: str = "") -> dict[str, Any]:
    """Flatten nested maps to dotted names, as rcl's YAML parser does."""
    out: dict[str, Any] = {}
    for key, val in d.items():
        name = f"{prefix}{key}"
        if isinstance(val, Mapping):
            out.update(flatten(val, name + "."))
        else:
            out[name] = val
    return out


def _node_key(key: str) -> str:
    return "/**" if key in ("/**", "**") else key.strip("/").split("/")[-1]


def parse_params(doc: Mapping) -> dict[str, dict[str, Any]]:
    """Split a parsed parameter file into ``{node: {name: value}}`` for the three nodes.

    The ``/**`` section is merged under each node's own section; node keys may carry a
    namespace or wildcards (``/robot/controller``, ``/**/controller``).
    """
    if not isinstance(doc, Mapping):
        raise ValueError("parameter file: top level must be a map of node names")
    sections: dict[str, dict[str, Any]] = {}
    for key, body in doc.items():
        if not isinstance(body, Mapping) or "ros__parameters" not in body:
            raise ValueError(f"parameter file: section {key!r} has no 'ros__parameters' map")
        params = body["ros__parameters"]
        if not isinstance(params, Mapping):
            raise ValueError(f"parameter file: {key}.ros__parameters must be a map")
        sections.setdefault(_node_key(str(key)), {}).update(flatten(params))
    common = sections.pop("/**", {})
    return {node: {**common, **sections.get(node, {})} for node in NODE_NAMES}


def load_params_file(path: str) -> dict[str, dict[str, Any]]:
    """Read a ROS 2 parameter YAML file into ``{node: {name: value}}``."""
    with open(path, encoding="utf-8") as fh:
        try:
            doc = yaml.safe_load(fh)
        except yaml.YAMLError as exc:
            raise ValueError(f"parameter file {path}: invalid YAML: {exc}") from None
    return parse_params(doc or {})
